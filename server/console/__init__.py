"""The operator console (viser): the headless console, worker, scene, tabs, review, driver, launch."""
