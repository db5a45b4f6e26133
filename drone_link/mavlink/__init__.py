"""MAVLink: the flight-controller bridge (``hapteleop drone --fc``) and the simulated flight
controller (``hapteleop fc-sim``). The only package that imports pymavlink."""
