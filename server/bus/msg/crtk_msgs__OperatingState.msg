# crtk_msgs/msg/OperatingState, as published by the dVRK's ROS 2 CRTK interface.
std_msgs/Header header
string state
bool is_homed
bool is_busy
