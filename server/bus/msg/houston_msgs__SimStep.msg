# Request to the simulator: advance simulated time by duration_s (sim/step), in whole physics
# steps (the nearest number of them); with until_idle an arm's name, stop as soon as that arm and
# its jaw are still (at most duration_s), as the in-process arm's wait does.
float64 duration_s
string until_idle
