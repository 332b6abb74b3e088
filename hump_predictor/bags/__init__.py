"""rosbag2 bags without ROS (rosbags): the typestore, reading, writing, the offline replay."""
