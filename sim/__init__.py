"""The pybullet bench: two PSMs, needles, cameras, cable-driven error, physical grasping."""
