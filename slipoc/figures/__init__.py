"""The studies' figures, drawn from the rows and runs the studies compute.

One module per paper, each function one figure as a bare
:class:`matplotlib.figure.Figure` (no pyplot, so no GUI backend and no global
figure list), callable from Python on rows a user computed without a problem file:

* :mod:`slipoc.figures.running`: Ankarali 2010 Fig. 3 (tracking error against damping);
* :mod:`slipoc.figures.walking`: Shahbazi 2017 Figs. 9 and 10 (walking control domains);
* :mod:`slipoc.figures.flat`: Chen 2020 Figs. 4-7 (flat-QP control against deadbeat);
* :mod:`slipoc.figures.gait`: a gait OCP's plan and its replay over the terrain;
* :mod:`slipoc.figures.closed_loop`: controllers run in closed loop on the exact model.

The run and event figures every study gets are :mod:`slipoc.plotting`'s.
"""
