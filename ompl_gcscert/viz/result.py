"""What a figure or plot of the package drew, and where it wrote it: :class:`FigureResult`."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["FigureResult"]


@dataclass(frozen=True, eq=False)
class FigureResult:
    """What a figure function drew, and where it wrote it.

    Attributes
    ----------
    name : str
        Figure name (``"decomposition"``, ``"method"``, ``"benchmark"``, ...).
    png, svg : Path
        The files written.
    regions : int
        Filled region patches (gid ``"region"``), one per region of the library.
    interfaces : dict of str to int
        Interface patches by kind: ``"overlap"``, ``"face"`` and, in the method figure,
        ``"pruned"`` (interfaces outside the informed ellipse).
    seeds : int
        Seed stars drawn (regions whose metadata holds a ``"seed"``).
    samples : int
        Sample points drawn (accepted interface samples or roadmap nodes).
    rejected_samples : int
        Samples the collision checker rejected (drawn as crosses).
    paths : tuple of str
        Labels of the paths drawn, in drawing order.
    balls : int
        Certificate balls drawn.
    legend : tuple of str
        Every legend entry of the figure.
    costs : dict of str to float
        The costs printed in the legend (path lengths, configuration units).
    facts : dict
        Further numbers of the figure (residual area, roadmap edges, penetration depth, ...).
    figure : matplotlib.figure.Figure
        The live figure, for inspection; it is not registered with pyplot.
    """

    name: str
    png: Path
    svg: Path
    regions: int = 0
    interfaces: dict[str, int] = field(default_factory=dict)
    seeds: int = 0
    samples: int = 0
    rejected_samples: int = 0
    paths: tuple[str, ...] = ()
    balls: int = 0
    legend: tuple[str, ...] = ()
    costs: dict[str, float] = field(default_factory=dict)
    facts: dict[str, Any] = field(default_factory=dict)
    figure: Any = field(default=None, repr=False)

    @property
    def files(self) -> tuple[Path, Path]:
        """``(png, svg)``."""
        return self.png, self.svg
