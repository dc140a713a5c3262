"""Certificate layer: the continuous clearance certificate and the OMPL validators built on it."""
