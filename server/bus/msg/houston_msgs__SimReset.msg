# Request to the simulator: start a trial (sim/reset).
uint32 config_id
uint32 needle_id
int64 seed
string giver
