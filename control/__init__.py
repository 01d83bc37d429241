"""The controller: servo loops, presentation, grasp policies, demonstrations, the handover loop."""
