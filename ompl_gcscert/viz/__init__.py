"""Visualisation layer: the method's figures, the plots of the experiments and the benchmark, and
the offline 3-D replay.

``style`` (the one plot style) → ``planar`` (planar models) → ``draw`` (the drawing kit) →
``figures`` (the three method figures) and ``plots`` (the data plots), each returning a
``result.FigureResult``; ``replay`` (HTML replay of a 3-D query) stands apart.
"""
