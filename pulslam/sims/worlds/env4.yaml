# env4 - the largest and most intricate test world: a hall with pillars and crates, a wing of
# rooms, and a cluttered store; two independent loops.
name: env4
description: hall with pillars and crates, a wing of rooms and a cluttered store (largest)
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 15.0, ymax: 9.75, wall_thickness: 0.1}
walls:
  # wing of rooms on the west (x < 4.6), doors into the hall
  - {points: [[4.6, 0.0], [4.6, 1.8]], thickness: 0.1}
  - {points: [[4.6, 2.7], [4.6, 6.2]], thickness: 0.1}
  - {points: [[4.6, 7.1], [4.6, 9.75]], thickness: 0.1}
  - {points: [[0.0, 3.6], [2.0, 3.6]], thickness: 0.1}
  - {points: [[2.9, 3.6], [4.6, 3.6]], thickness: 0.1}
  - {points: [[0.0, 6.8], [1.2, 6.8]], thickness: 0.1}
  - {points: [[2.1, 6.8], [4.6, 6.8]], thickness: 0.1}
  # the store in the north-east (x > 10, y > 6), two doors
  - {points: [[10.0, 9.75], [10.0, 8.8]], thickness: 0.1}
  - {points: [[10.0, 7.9], [10.0, 6.0], [11.4, 6.0]], thickness: 0.1}
  - {points: [[12.3, 6.0], [15.0, 6.0]], thickness: 0.1}
  # a dog-leg wall in the hall
  - {points: [[7.0, 5.2], [8.6, 5.2], [8.6, 7.6]], thickness: 0.1}
boxes:
  # hall crates
  - {center: [6.6, 2.0], size: [0.9, 0.9]}
  - {center: [9.2, 1.2], size: [1.2, 0.6], angle: 0.5}
  - {center: [11.8, 3.0], size: [1.4, 1.0]}
  - {center: [7.2, 8.6], size: [1.0, 0.6]}
  - {center: [14.2, 0.8], size: [1.0, 1.0], angle: 0.785}
  # store shelves and boxes
  - {center: [11.2, 9.35], size: [2.0, 0.5]}
  - {center: [13.3, 8.2], size: [0.5, 2.2]}
  - {center: [11.6, 7.6], size: [0.7, 0.7]}
  - {center: [14.6, 6.6], size: [0.6, 0.6]}
  # room furniture
  - {center: [0.8, 0.5], size: [1.2, 0.7]}
  - {center: [3.9, 5.2], size: [0.8, 1.4]}
  - {center: [1.0, 9.2], size: [1.6, 0.8]}
  - {center: [3.6, 8.4], size: [0.6, 0.6], angle: 0.4}
circles:
  # pillars
  - {center: [6.4, 4.0], radius: 0.25}
  - {center: [10.0, 4.4], radius: 0.25}
  - {center: [13.6, 4.4], radius: 0.25}
  - {center: [6.2, 6.6], radius: 0.2}
  - {center: [8.0, 3.4], radius: 0.15}
  - {center: [12.6, 1.6], radius: 0.15}
  - {center: [2.4, 1.8], radius: 0.2}
  - {center: [1.9, 5.1], radius: 0.15}
polygons:
  - {points: [[7.6, 0.0], [8.4, 0.0], [8.0, 0.6]]}
  - {points: [[14.0, 2.6], [15.0, 2.2], [15.0, 3.4]]}
starts:
  - [5.6, 4.5, 0.0]
t_max: 420.0
