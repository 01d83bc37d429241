# crtk_msgs/msg/StringStamped: the dVRK's state_command ("enable", "disable", "home", ...).
std_msgs/Header header
string string
