# tb3_house - the real ROS map_server map of the ROBOTIS Gazebo world turtlebot3_house,
# built by SLAM (from Tiryoh/turtlebot3_neonavigation, maps/, MIT licence; world by ROBOTIS).
# The first six keys are the original map file's; the rest are pulslam metadata.
# See pulslam/data/NOTICE.md.
image: turtlebot3_house.pgm
resolution: 0.050000
origin: [-10.000000, -10.000000, 0.000000]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
name: tb3_house
description: real ROS map of the TurtleBot3 Gazebo house (SLAM-built, 0.05 m)
t_max: 300.0
