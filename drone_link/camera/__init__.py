"""Camera sources of the drone side: where the onboard pipeline's RGB-D frames come from."""
