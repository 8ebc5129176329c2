"""The ASAM OpenCRG C API (third_party/opencrg-c-api, release 1.2.0) through ctypes: the
reference the OpenCRG tests hold ``tire_enveloping.io.crg`` to.

``reference_api()`` compiles the sources with gcc into ``build/opencrg-c-api/`` on first use
(cached by a hash of the sources; a few seconds) and loads the shared library. Every query
here is the plain C call: ``crgLoaderReadFile`` + ``crgDataSetModifiersApply``, then
``crgEvaluv2z`` / ``crgEvalxy2uv`` / ... on contact points, a fresh one per query where the
C API's answer depends on a contact point's search history (xy -> uv).
"""

from __future__ import annotations

import ctypes as C
import hashlib
import os
import shutil
import subprocess
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path
from typing import Iterator

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SOURCES = ROOT / 'third_party' / 'opencrg-c-api'
CACHE = ROOT / 'build' / 'opencrg-c-api'
BORDER = {'none': 0, 'ex_zero': 1, 'ex_keep': 2, 'repeat': 3, 'reflect': 4}
_OPT_BORDER_U, _OPT_BORDER_V, _OPT_OFFSET_U, _OPT_OFFSET_V = 1, 2, 5, 6


def build() -> Path:
    """The shared library, compiled once per version of the sources."""
    files = sorted((SOURCES / 'src').glob('*.c'))
    h = hashlib.sha256()
    for f in files + sorted((SOURCES / 'inc').glob('*.h')):
        h.update(f.name.encode() + f.read_bytes())
    lib = CACHE / f'libOpenCRG-{h.hexdigest()[:16]}.so'
    if not lib.exists():
        if shutil.which('gcc') is None:
            raise RuntimeError('gcc is needed to build the OpenCRG reference (third_party/opencrg-c-api)')
        CACHE.mkdir(parents=True, exist_ok=True)
        tmp = lib.with_name(f'{lib.name}.{os.getpid()}.tmp')
        subprocess.run(
            ['gcc', '-O2', '-shared', '-fPIC', '-I', str(SOURCES / 'inc'), *map(str, files), '-o', str(tmp), '-lm'],
            check=True,
            capture_output=True,
        )
        os.replace(tmp, lib)
    return lib


@contextmanager
def _cwd(path: Path) -> Iterator[None]:
    old = os.getcwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


class RefApi:
    """The loaded C library with argument types declared."""

    def __init__(self, lib: Path) -> None:
        self.lib = L = C.CDLL(str(lib))
        d = C.POINTER(C.c_double)
        L.crgLoaderReadFile.argtypes = [C.c_char_p]
        for name in ('crgEvaluv2z', 'crgEvalxy2z'):
            getattr(L, name).argtypes = [C.c_int, C.c_double, C.c_double, d]
        for name in ('crgEvalxy2uv', 'crgEvaluv2xy', 'crgEvaluv2pk'):
            getattr(L, name).argtypes = [C.c_int, C.c_double, C.c_double, d, d]
        for name in ('crgDataSetGetURange', 'crgDataSetGetVRange', 'crgDataSetGetIncrements'):
            getattr(L, name).argtypes = [C.c_int, d, d]
        L.crgContactPointOptionSetInt.argtypes = [C.c_int, C.c_uint, C.c_int]
        L.crgContactPointOptionSetDouble.argtypes = [C.c_int, C.c_uint, C.c_double]
        L.crgMsgSetLevel(0)  # fatal messages only: keep the test output clean

    def load(self, path: Path, *, cwd: Path | None = None) -> RefDataSet | None:
        """Load and apply the modifiers; None when the C API refuses the file. Relative file
        references resolve from ``cwd`` (default: the file's folder), as the C API does."""
        path = Path(path).resolve()
        with _cwd(cwd or path.parent):
            ds = self.lib.crgLoaderReadFile(str(path).encode())
        if ds <= 0:
            return None
        self.lib.crgDataSetModifiersApply(ds)
        return RefDataSet(self, ds)


class RefDataSet:
    """One C API data set; evaluations loop over the points in Python (reference, not fast)."""

    def __init__(self, api: RefApi, ds: int, **options: object) -> None:
        self.api, self.ds, self.options = api, ds, options

    def with_options(
        self,
        *,
        border_u: str | None = None,
        border_v: str | None = None,
        offset_u: float | None = None,
        offset_v: float | None = None,
    ) -> RefDataSet:
        return RefDataSet(self.api, self.ds, border_u=border_u, border_v=border_v, offset_u=offset_u, offset_v=offset_v)

    def _pair(self, fn: object) -> tuple[float, float]:
        a, b = C.c_double(), C.c_double()
        fn(self.ds, C.byref(a), C.byref(b))  # type: ignore[operator]
        return a.value, b.value

    def u_range(self) -> tuple[float, float]:
        return self._pair(self.api.lib.crgDataSetGetURange)

    def v_range(self) -> tuple[float, float]:
        return self._pair(self.api.lib.crgDataSetGetVRange)

    def _cp(self) -> int:
        L, o = self.api.lib, self.options
        cp = L.crgContactPointCreate(self.ds)
        for key, opt in (('border_u', _OPT_BORDER_U), ('border_v', _OPT_BORDER_V)):
            if o.get(key) is not None:
                L.crgContactPointOptionSetInt(cp, opt, BORDER[str(o[key])])
        for key, opt in (('offset_u', _OPT_OFFSET_U), ('offset_v', _OPT_OFFSET_V)):
            if o.get(key) is not None:
                L.crgContactPointOptionSetDouble(cp, opt, float(o[key]))  # type: ignore[arg-type]
        return cp

    def _eval(self, name: str, a: np.ndarray, b: np.ndarray, nout: int, fresh: bool) -> np.ndarray:
        L = self.api.lib
        fn = getattr(L, name)
        a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
        out = np.full((nout, a.size), np.nan)
        res = [C.c_double() for _ in range(nout)]
        refs = [C.byref(r) for r in res]
        cp = -1 if fresh else self._cp()
        for k in range(a.size):
            if fresh:
                cp = self._cp()
            if fn(cp, float(a[k]), float(b[k]), *refs):
                out[:, k] = [r.value for r in res]
            if fresh:
                L.crgContactPointDelete(cp)
        if not fresh:
            L.crgContactPointDelete(cp)
        return out

    def uv2z(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self._eval('crgEvaluv2z', u, v, 1, False)[0]

    def uv2xy(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x, y = self._eval('crgEvaluv2xy', u, v, 2, False)
        return x, y

    def xy2uv(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A fresh contact point per query: the C API's search depends on its history."""
        u, v = self._eval('crgEvalxy2uv', x, y, 2, True)
        return u, v

    def xy2z(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return self._eval('crgEvalxy2z', x, y, 1, True)[0]


@lru_cache(maxsize=1)
def reference_api() -> RefApi:
    return RefApi(build())
