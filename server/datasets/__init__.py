"""Making data: segmentation renders, grasp demonstrations, stereo snapshots and their estimates."""
