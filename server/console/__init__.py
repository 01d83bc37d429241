"""The operator console (viser): session, control worker, scene, tabs, review, scripted client, launch."""
