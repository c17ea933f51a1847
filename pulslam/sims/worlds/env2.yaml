# env2 - a small indoor test world: a two-door side room and a corridor loop around a
# central core (a loop, so closing it matters for SLAM).
name: env2
description: side room + corridor loop around a central core (smallest test world)
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 10.2, ymax: 6.5, wall_thickness: 0.1}
walls:
  # wall between the side room and the loop, with two doors (y 1.0-1.9 and 4.6-5.5)
  - {points: [[3.5, 0.0], [3.5, 1.0]], thickness: 0.1}
  - {points: [[3.5, 1.9], [3.5, 4.6]], thickness: 0.1}
  - {points: [[3.5, 5.5], [3.5, 6.5]], thickness: 0.1}
  # a partition inside the side room
  - {points: [[0.0, 3.2], [1.9, 3.2]], thickness: 0.1}
  # a short wall on the right making a niche
  - {points: [[8.6, 0.0], [8.6, 1.6]], thickness: 0.1}
boxes:
  - {center: [6.5, 3.25], size: [3.4, 2.0]}      # central core
  - {center: [0.45, 0.9], size: [0.6, 1.2]}      # cabinet
  - {center: [2.9, 6.05], size: [0.8, 0.5]}      # desk
  - {center: [9.5, 5.8], size: [0.6, 0.6]}       # box
circles:
  - {center: [1.8, 4.9], radius: 0.2}
  - {center: [9.3, 3.3], radius: 0.15}
starts:
  - [1.0, 2.0, 0.0]
t_max: 200.0
