"""The bus: CDR, keys, zenoh sessions, the client, the simulator node, local rigs, the robot check."""
