# One event of a trial: a phase starting or iterating, with its figures.
std_msgs/Header header
string arm
string phase
uint32 iteration
float64 update_size
uint32 inliers
string text
