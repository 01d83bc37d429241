# Request to the simulator: advance simulated time by duration_s (sim/step).
float64 duration_s
