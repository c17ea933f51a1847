# env3 - a mid-sized office: a corridor through the middle with three rooms on each side;
# neighbouring rooms connect through inner doors, so the corridor and rooms form loops.
name: env3
description: office of six rooms along a central corridor, with loops through the rooms
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 12.5, ymax: 8.4, wall_thickness: 0.1}
walls:
  # south corridor wall (y = 3.4) with a door into each south room
  - {points: [[0.0, 3.4], [1.4, 3.4]], thickness: 0.1}
  - {points: [[2.3, 3.4], [5.4, 3.4]], thickness: 0.1}
  - {points: [[6.3, 3.4], [9.6, 3.4]], thickness: 0.1}
  - {points: [[10.5, 3.4], [12.5, 3.4]], thickness: 0.1}
  # north corridor wall (y = 5.0) with a door into each north room
  - {points: [[0.0, 5.0], [2.6, 5.0]], thickness: 0.1}
  - {points: [[3.5, 5.0], [6.6, 5.0]], thickness: 0.1}
  - {points: [[7.5, 5.0], [10.8, 5.0]], thickness: 0.1}
  - {points: [[11.7, 5.0], [12.5, 5.0]], thickness: 0.1}
  # south room partitions, with inner doors (y 1.2-2.1)
  - {points: [[4.1, 0.0], [4.1, 1.2]], thickness: 0.1}
  - {points: [[4.1, 2.1], [4.1, 3.4]], thickness: 0.1}
  - {points: [[8.3, 0.0], [8.3, 3.4]], thickness: 0.1}
  # north room partitions, one with an inner door (y 6.3-7.2)
  - {points: [[4.4, 5.0], [4.4, 8.4]], thickness: 0.1}
  - {points: [[8.6, 5.0], [8.6, 6.3]], thickness: 0.1}
  - {points: [[8.6, 7.2], [8.6, 8.4]], thickness: 0.1}
boxes:
  - {center: [0.9, 0.45], size: [1.4, 0.7]}     # desks and cabinets
  - {center: [6.2, 0.4], size: [1.6, 0.6]}
  - {center: [12.1, 1.5], size: [0.6, 1.8]}
  - {center: [2.0, 7.95], size: [1.8, 0.7]}
  - {center: [6.5, 6.9], size: [1.2, 0.8], angle: 0.3}
  - {center: [11.8, 7.8], size: [1.0, 0.8]}
circles:
  - {center: [2.6, 1.9], radius: 0.2}
  - {center: [10.4, 1.6], radius: 0.25}
  - {center: [10.2, 6.8], radius: 0.2}
starts:
  - [1.0, 4.2, 0.0]
t_max: 300.0
