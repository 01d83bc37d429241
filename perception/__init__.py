"""Needle perception from stereo RGB (segmentation, triangulation, RANSAC circle)."""
