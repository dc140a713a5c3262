"""Visualisation layer: the method's figures, the experiment plots and the offline 3-D replay."""
