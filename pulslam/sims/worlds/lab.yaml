# lab - a cluttered laboratory of about 60 m2: benches and desks (seen by a 2D lidar at
# 0.19 m as their legs, so the robot can pass under them), chairs (four legs each), cabinets
# along the walls, a solid central island and boxes on the floor.
name: lab
description: cluttered lab, about 60 m2, with tables, chairs, cabinets and boxes
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 9.0, ymax: 7.7, wall_thickness: 0.12}
walls:
  # a half-height partition splitting off the store corner, with an opening
  - {points: [[6.2, 7.7], [6.2, 5.6]], thickness: 0.1}
boxes:
  - {center: [0.300, 3.500], size: [0.600, 2.000], angle: 0.000}  # cabinet
  - {center: [2.600, 7.400], size: [1.800, 0.600], angle: 0.000}  # cabinet
  - {center: [8.700, 1.600], size: [0.600, 2.400], angle: 0.000}  # cabinet
  - {center: [4.600, 0.300], size: [1.200, 0.600], angle: 0.000}  # cabinet
  - {center: [7.500, 7.400], size: [1.600, 0.600], angle: 0.000}  # cabinet
  - {center: [4.400, 3.800], size: [2.400, 0.900], angle: 0.000}  # island
  - {center: [6.900, 6.100], size: [0.500, 0.500], angle: 0.300}  # box
  - {center: [7.600, 5.900], size: [0.400, 0.400], angle: 0.000}  # box
  - {center: [1.400, 0.350], size: [0.500, 0.500], angle: 0.000}  # box
  - {center: [8.550, 4.300], size: [0.600, 0.500], angle: 0.000}  # box
  - {center: [3.300, 5.800], size: [0.400, 0.400], angle: 0.600}  # box
  # table, bench and chair legs
  - {center: [0.785, 1.185], size: [0.050, 0.050], angle: 0.000}
  - {center: [0.785, 1.815], size: [0.050, 0.050], angle: 0.000}
  - {center: [2.215, 1.185], size: [0.050, 0.050], angle: 0.000}
  - {center: [2.215, 1.815], size: [0.050, 0.050], angle: 0.000}
  - {center: [0.785, 5.285], size: [0.050, 0.050], angle: 0.000}
  - {center: [0.785, 5.915], size: [0.050, 0.050], angle: 0.000}
  - {center: [2.215, 5.285], size: [0.050, 0.050], angle: 0.000}
  - {center: [2.215, 5.915], size: [0.050, 0.050], angle: 0.000}
  - {center: [5.885, 1.085], size: [0.050, 0.050], angle: 0.000}
  - {center: [5.885, 1.715], size: [0.050, 0.050], angle: 0.000}
  - {center: [7.315, 1.085], size: [0.050, 0.050], angle: 0.000}
  - {center: [7.315, 1.715], size: [0.050, 0.050], angle: 0.000}
  - {center: [5.985, 3.085], size: [0.050, 0.050], angle: 0.000}
  - {center: [5.985, 4.515], size: [0.050, 0.050], angle: 0.000}
  - {center: [6.615, 3.085], size: [0.050, 0.050], angle: 0.000}
  - {center: [6.615, 4.515], size: [0.050, 0.050], angle: 0.000}
  - {center: [3.850, 5.618], size: [0.050, 0.050], angle: 0.200}
  - {center: [3.745, 6.138], size: [0.050, 0.050], angle: 0.200}
  - {center: [5.055, 5.862], size: [0.050, 0.050], angle: 0.200}
  - {center: [4.950, 6.382], size: [0.050, 0.050], angle: 0.200}
  - {center: [1.034, 2.147], size: [0.040, 0.040], angle: 0.100}
  - {center: [0.997, 2.516], size: [0.040, 0.040], angle: 0.100}
  - {center: [1.403, 2.184], size: [0.040, 0.040], angle: 0.100}
  - {center: [1.366, 2.553], size: [0.040, 0.040], angle: 0.100}
  - {center: [1.782, 2.155], size: [0.040, 0.040], angle: -0.200}
  - {center: [1.855, 2.518], size: [0.040, 0.040], angle: -0.200}
  - {center: [2.145, 2.082], size: [0.040, 0.040], angle: -0.200}
  - {center: [2.218, 2.445], size: [0.040, 0.040], angle: -0.200}
  - {center: [1.178, 4.569], size: [0.040, 0.040], angle: 0.300}
  - {center: [1.069, 4.922], size: [0.040, 0.040], angle: 0.300}
  - {center: [1.531, 4.678], size: [0.040, 0.040], angle: 0.300}
  - {center: [1.422, 5.031], size: [0.040, 0.040], angle: 0.300}
  - {center: [6.115, 2.015], size: [0.040, 0.040], angle: 0.000}
  - {center: [6.115, 2.385], size: [0.040, 0.040], angle: 0.000}
  - {center: [6.485, 2.015], size: [0.040, 0.040], angle: 0.000}
  - {center: [6.485, 2.385], size: [0.040, 0.040], angle: 0.000}
  - {center: [7.126, 1.849], size: [0.040, 0.040], angle: 0.500}
  - {center: [6.949, 2.174], size: [0.040, 0.040], angle: 0.500}
  - {center: [7.451, 2.026], size: [0.040, 0.040], angle: 0.500}
  - {center: [7.274, 2.351], size: [0.040, 0.040], angle: 0.500}
  - {center: [5.415, 4.115], size: [0.040, 0.040], angle: 0.000}
  - {center: [5.415, 4.485], size: [0.040, 0.040], angle: 0.000}
  - {center: [5.785, 4.115], size: [0.040, 0.040], angle: 0.000}
  - {center: [5.785, 4.485], size: [0.040, 0.040], angle: 0.000}
  - {center: [4.802, 5.058], size: [0.040, 0.040], angle: 0.400}
  - {center: [4.658, 5.398], size: [0.040, 0.040], angle: 0.400}
  - {center: [5.142, 5.202], size: [0.040, 0.040], angle: 0.400}
  - {center: [4.998, 5.542], size: [0.040, 0.040], angle: 0.400}
  - {center: [3.255, 2.882], size: [0.040, 0.040], angle: 0.200}
  - {center: [3.182, 3.245], size: [0.040, 0.040], angle: 0.200}
  - {center: [3.618, 2.955], size: [0.040, 0.040], angle: 0.200}
  - {center: [3.545, 3.318], size: [0.040, 0.040], angle: 0.200}
circles:
  - {center: [0.5, 6.9], radius: 0.2}  # bin
  - {center: [7.8, 4.9], radius: 0.15}  # gas bottle
starts:
  - [3.0, 2.4, 0.0]
t_max: 240.0
