"""The path sampler's compiled kernels (numba, ``cache=True``), one module per concern:
:mod:`~planners.paths.rng` (xoshiro256** streams), :mod:`~planners.paths.rrt_kernel` (the RRT
of OMPL's ``geometric::RRT``, step 1 of :mod:`planners.rrt`), :mod:`~planners.paths.simplify`
(shortcut and smoothing, steps 2-3), :mod:`~planners.paths.walk` (the constant-speed walk,
step 4), :mod:`~planners.paths.fan` (the walk's chord fan: which chords from one point its
nearby walls decide), :mod:`~planners.paths.argsort` (numba's argsort order as a leaf kernel),
:mod:`~planners.paths.polyline` (arc length on polylines) and
:mod:`~planners.paths.batch` (the compiled backend's whole-batch pipeline).

:mod:`planners.rrt` and :mod:`planners.ompl_backend` call them with the city's
:class:`~pursuit_env.city_arrays.CityArrays` (``city_arrays(city)``: its kernel arrays and the
segment test's scratch) and ``bounds = (x0, y0, x1, y1)``; the point and segment tests they use
are the world's (:mod:`pursuit_env.geometry`).  This folder is part of the kernels' cache key
(``planners/__init__.py``).
"""
