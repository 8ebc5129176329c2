"""The project's own hot paths, compiled with numba, in one place.

Everything here is a plain function over floats and numpy arrays (no objects), compiled on
first use and cached on disk (``cache=True``; ``make setup`` warms the cache: tire_enveloping/warm_kernels.py). The Python
classes of the model (``tandem.TandemSolver``, ``tandem3d.Tandem3D``) hold the data and call
these; each kernel repeats the IEEE operations of the reference formulas in the docstrings of
those classes, so results do not depend on which path computed them.

* :mod:`.basic_curve`: the exact basic curve's tabulation (``cam.BasicCurve``).
* :mod:`.tandem2d`: the a_c loop of the 2D tandem cam on a tabulated basic curve, per tick and
  over a whole run (``TandemSolver.solve_array``: fits, replay).
* :mod:`.effects`: effect laws that run sample by sample over a run (the hysteresis' play
  operator).
* :mod:`.sections`: a road along a straight line as breakpoints (profile, grid, OpenCRG) and
  an upper bound of a road's heights; :mod:`.camscan`: the exact height of one cam over such a
  section; :mod:`.rows`: the n-row (3D) tick (sections under the rows, the a_c loop, the plane).
* :mod:`.crg_eval`, :mod:`.crg`: OpenCRG roads (the ASAM C API's uv -> z and xy -> uv on a fresh
  contact point; sections at the road's own data lines); ``io.crg.CrgSurface.kernel_spec``
  (``io/_crg_kernel.py``) packs their arrays.
"""
