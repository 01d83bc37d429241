# Estimated state of a needle of known radius, in header.frame_id (metres).
std_msgs/Header header
bool found
string reason
geometry_msgs/Point center
geometry_msgs/Vector3 normal
geometry_msgs/Point tip
float64 radius_m
uint32 inliers
uint32 points
float64 confidence
