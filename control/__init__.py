"""PSM kinematics, command safety, the arm/camera interfaces and (later) the controller."""
