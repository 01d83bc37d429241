# Answer of a simulator service: whether it was done, and why not; the sim time after it.
bool ok
string reason
float64 sim_time_s
