# Counts of commands a node accepted and dropped per key, and the last reason it dropped one.
std_msgs/Header header
string[] keys
uint32[] accepted
uint32[] dropped
string last_reason
