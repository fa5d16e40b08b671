"""The outputs' valid values and defaults, in a module that imports nothing heavy.

The command line shows them in its ``--help`` before any output module (matplotlib, meshcat)
is imported; the modules that use them import them from here (:mod:`holoforce.outputs.plots`,
:mod:`holoforce.outputs.scene`), so each is declared once.
"""

from __future__ import annotations

#: File formats of the figures (:func:`holoforce.outputs.plots.save_figure`).
FORMATS = ("png", "svg", "pdf")
#: Resolution of the raster (PNG) figures, dots per inch.
DEFAULT_DPI = 100
#: Frames per second of simulated time in the HTML animation.
DEFAULT_FPS = 30

#: What a run can write (``holoforce run --outputs``, ``holoforce.run(outputs=...)``): the log
#: ``log.npz``, ``summary.json``, ``report.md``, the plots (and the paper's figures for its
#: example) and the 3-D animation ``view.html``.
OUTPUTS = ("log", "summary", "report", "plots", "view")
#: What a run writes by default: everything.
DEFAULT_OUTPUTS = OUTPUTS
