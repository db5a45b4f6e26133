"""Drone side of hapteleop: the messages and frames both ends share, the onboard estimator,
the controllers, the simulator of the paper's platform and the link to the station."""
