"""The contract every layer shares: errors, the arm and camera interfaces, transforms, the needle
state, the bench description, the PSM model and the command safety layer."""
