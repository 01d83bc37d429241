# Answer of a simulator service: whether it was done, and why not; the sim time after it; for
# sim/step with until_idle, whether the arm came to rest within the duration.
bool ok
string reason
float64 sim_time_s
bool idle
