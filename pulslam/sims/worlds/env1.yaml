# env1 - the training world of the paper: a 15 m x 3 m room with cylinders whose
# density grows from left to right; the robot starts on the left.
name: env1
description: 15 m x 3 m training room, cylinder density growing left to right
resolution: 0.02
bounds: {xmin: 0.0, ymin: 0.0, xmax: 15.0, ymax: 3.0, wall_thickness: 0.1}
circles:
  - {center: [4.71, 2.02], radius: 0.10}
  - {center: [3.66, 2.17], radius: 0.15}
  - {center: [6.55, 2.03], radius: 0.15}
  - {center: [5.67, 1.10], radius: 0.15}
  - {center: [6.88, 0.96], radius: 0.10}
  - {center: [8.19, 0.68], radius: 0.15}
  - {center: [8.23, 1.53], radius: 0.10}
  - {center: [7.60, 2.18], radius: 0.15}
  - {center: [8.80, 2.27], radius: 0.10}
  - {center: [9.40, 0.95], radius: 0.15}
  - {center: [10.25, 1.63], radius: 0.10}
  - {center: [9.61, 2.31], radius: 0.15}
  - {center: [10.72, 0.72], radius: 0.15}
  - {center: [10.66, 2.25], radius: 0.10}
  - {center: [12.11, 2.30], radius: 0.15}
  - {center: [11.58, 1.42], radius: 0.15}
  - {center: [12.31, 1.25], radius: 0.10}
  - {center: [12.89, 2.33], radius: 0.10}
  - {center: [11.92, 0.66], radius: 0.10}
  - {center: [12.78, 0.65], radius: 0.15}
  - {center: [13.43, 1.45], radius: 0.15}
  - {center: [14.50, 0.93], radius: 0.15}
  - {center: [14.18, 2.02], radius: 0.10}
  - {center: [13.69, 0.66], radius: 0.15}
  - {center: [14.75, 2.43], radius: 0.10}
  - {center: [14.89, 1.71], radius: 0.10}
  - {center: [13.60, 2.42], radius: 0.10}
starts:
  - [1.0, 1.5, 0.0]
t_max: 180.0
