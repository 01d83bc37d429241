# Ground truth of the simulator (sim/ground_truth), for the scorer only; header.stamp is sim time.
std_msgs/Header header
string[] holders
geometry_msgs/Pose needle_pose
string[] tool_names
geometry_msgs/Pose[] tool_poses
uint32 config_id
uint32 needle_id
