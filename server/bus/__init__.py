"""The bus: CDR, key table, zenoh session, the client, the simulator node, the bridge and the robot check."""
