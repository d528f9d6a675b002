"""crane_leveling: the leveling law (ROS-free) and the controller node."""
