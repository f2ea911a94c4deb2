"""uvms_ros_common: ROS 2 plumbing shared by every node package."""
