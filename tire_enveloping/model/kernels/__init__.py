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


numba's on-disk cache checks only the timestamp of the file that defines a kernel, not of the
kernels it inlines from the other files here: :func:`drop_stale_cache` (run on import) drops
every cached kernel of this package when any of its sources changed since the cache was
written (the default cache beside the sources; with ``NUMBA_CACHE_DIR`` set, clear that
yourself after editing a kernel).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

STAMP = "kernels.sources"  # the digest of the sources the cached kernels were compiled from


def drop_stale_cache(here: Path | None = None) -> bool:
    """Remove the cached kernels in ``here``/__pycache__ (default: this package) when the
    package's sources differ from those the cache was built from; True when it removed them."""
    here = Path(__file__).resolve().parent if here is None else here
    h = hashlib.blake2b(digest_size=16)
    for src in sorted(here.glob("*.py")):
        h.update(src.name.encode())
        h.update(src.read_bytes())
    digest = h.hexdigest()
    cache = here / "__pycache__"
    stamp = cache / STAMP
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        for f in [*cache.glob("*.nbi"), *cache.glob("*.nbc")]:
            f.unlink(missing_ok=True)
        cache.mkdir(exist_ok=True)
        tmp = cache / f".{STAMP}.{os.getpid()}"
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError:  # a read-only install: numba keeps its cache elsewhere
        return False
    return True


drop_stale_cache()
