"""The Taylor bound of elgen.proof.trig_box as compiled C (csrc/trig_taylor.c): the hot loop of the searches.

The kernel is one fixed C source; a series enters it as data (frequencies, coefficients, moments), so a model
needs no compilation of its own (a 7-joint arm's M has 10⁴ terms: as unrolled code it would take minutes to
compile, as data it is read once per chunk of 8 boxes). It performs the same IEEE double operations as the
NumPy path (TrigMatrix._taylor_numpy): products of table entries, the coefficient product, dot products per
entry, the eigenbasis transforms, the 2 x 2 compression and Collatz–Wielandt bounds. The a-priori margins of
elgen.proof.trig_box's docstring hold for these operations in any summation order, so the bound is rigorous
for the same reason. The flags are fixed here and never taken from $ELGEN_CFLAGS_EXTRA: -ffp-contract=off and
no -ffast-math, so each operation is one correctly rounded IEEE operation in round-to-nearest (the default
mode, which Python does not change). The eigenbasis comes from a Jacobi iteration instead of LAPACK; any float
basis is valid (its non-orthogonality is measured and paid for).

The library is built once per compiler and source into ``<codegen root>/.proof-kernels/<hash>/`` (or the
per-user temp folder when that cannot be written). Without a C compiler the NumPy path is used
(``available()`` is False; the method string then does not say "C kernel").
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import shlex
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).parent / "csrc" / "trig_taylor.c"
FLAGS = ("-O3", "-fPIC", "-std=gnu99", "-ffp-contract=off", "-fno-math-errno", "-shared")
NMAX, KMAX = 12, 4096          # as in the C source

_lib = None
_tried = False
_why = ""

_I = ctypes.POINTER(ctypes.c_int)
_D = ctypes.POINTER(ctypes.c_double)


class _Model(ctypes.Structure):
    _fields_ = [("n", ctypes.c_int), ("nz", ctypes.c_int), ("ne", ctypes.c_int), ("T", ctypes.c_int),
                ("np", ctypes.c_int), ("ng", ctypes.c_int), ("D", ctypes.c_int),
                ("gsize", _I), ("gcoord", _I), ("gnkeys", _I), ("gkeys", _I), ("inv", _I),
                ("wr", _D), ("wi", _D), ("ent_start", _I), ("wptr", _I), ("widx", _I), ("wval", _D),
                ("pi", _I), ("pj", _I), ("ki", _I), ("li", _I), ("kk", _I), ("ck", _D),
                ("mw0", _D), ("mw1", _D), ("mw3", _D), ("me0", _D), ("me1", _D), ("me2", _D),
                ("const_rad", _D), ("weight_k", _D), ("infl", ctypes.c_double)]


def _compiler() -> tuple[list[str], str]:
    """$CC (split like a shell would) or gcc, and the first line of its --version (part of the library's key).
    The same rule as elgen.codegen.compiler, which this layer does not import."""
    command = shlex.split(os.environ.get("CC", "") or "gcc")
    if not command or shutil.which(command[0]) is None:
        raise OSError(f"C compiler {command[0] if command else '$CC'!r} not found")
    out = subprocess.run([*command, "--version"], capture_output=True, text=True, timeout=60)
    lines = (out.stdout or out.stderr).strip().splitlines()
    return command, lines[0] if lines else "unknown"


def _roots() -> list[Path]:
    """<codegen root>/.proof-kernels ($ELGEN_CODEGEN_DIR, else ./codegen_out, as elgen.codegen.cache), then the
    per-user temp folder."""
    root = Path(os.environ.get("ELGEN_CODEGEN_DIR") or "codegen_out").expanduser().resolve()
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return [root / ".proof-kernels", Path(tempfile.gettempdir()) / f"elgen-codegen-{uid}" / ".proof-kernels"]


def _build() -> str:
    command, version = _compiler()
    text = SOURCE.read_bytes()
    key = hashlib.sha256(text + repr((tuple(command), version, FLAGS)).encode()).hexdigest()[:16]
    for root in _roots():
        folder = root / key
        lib = folder / "libtrig_taylor.so"
        if lib.is_file():
            return str(lib)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".tmp-{os.getpid()}.so"
            proc = subprocess.run([*command, *FLAGS, "-o", str(tmp), str(SOURCE), "-lm"], cwd=str(folder),
                                  capture_output=True, text=True, timeout=600)
            if proc.returncode != 0:
                raise RuntimeError(f"the C compiler failed (exit {proc.returncode}): {(proc.stdout + proc.stderr).strip()}")
            os.replace(tmp, lib)
            return str(lib)
        except OSError:
            continue
    raise OSError("no writable folder for the proof kernel")


def library():
    """The loaded kernel, or None (no C compiler, or it failed: ``reason()`` says why)."""
    global _lib, _tried, _why
    if not _tried:
        _tried = True
        if os.environ.get("ELGEN_PROOF_NO_C"):
            _why = "ELGEN_PROOF_NO_C is set"
            return None
        try:
            lib = ctypes.CDLL(_build())
            lib.trig_taylor.restype = ctypes.c_int
            lib.trig_taylor.argtypes = [ctypes.POINTER(_Model), ctypes.c_int, _D, _D, _D, _D, _D, _D]
            _lib = lib
        except Exception as exc:                 # no compiler, a failed build: the NumPy path stays
            _why = f"{type(exc).__name__}: {exc}"
    return _lib


def available() -> bool:
    return library() is not None


def reason() -> str:
    return _why


def _ptr(a: np.ndarray, ct):
    return a.ctypes.data_as(ctypes.POINTER(ct))


class TaylorKernel:
    """A TrigMatrix's data laid out for the C kernel (terms sorted by entry, sparse gradient/Hessian weights)."""

    def __init__(self, H):
        nz, n = H.nz, H.n
        self.ok = 1 <= nz <= NMAX and n <= NMAX and H.T > 0 and 1 <= len(H.groups) <= 2 and \
            all(len(keys) <= KMAX for _, keys, _ in H.groups)
        if not self.ok:
            return
        self.n, self.nz, self.D = n, nz, int(H.D.max())
        order = np.argsort(H.ent, kind="stable")
        self.keep = []                                   # arrays the struct points into
        A = H.alpha[order]
        ent = H.ent[order]
        w = H.w[order]
        inv = np.stack([g[2][order] for g in H.groups], axis=1).astype(np.int32)
        start = np.searchsorted(ent, np.arange(H.ne + 1)).astype(np.int32)
        # per term: slot 0 (value, weight 1 on Re), 1 + k (α_k on Im), 1 + nz + p (α_k α_l on Re); nonzero only
        W = np.concatenate([np.ones((H.T, 1)), A.astype(float),
                            (A[:, H.ki] * A[:, H.li]).astype(float)], axis=1)
        rows, cols = np.nonzero(W)
        wptr = np.searchsorted(rows, np.arange(H.T + 1)).astype(np.int32)
        gsize = np.array([len(g[0]) for g in H.groups], np.int32)
        gcoord = np.concatenate([np.asarray(g[0]) for g in H.groups]).astype(np.int32)
        gnkeys = np.array([len(g[1]) for g in H.groups], np.int32)
        gkeys = np.concatenate([(np.asarray(g[1]) + self.D).ravel() for g in H.groups]).astype(np.int32)
        nzc = nz
        infl = 1 + 4 * (H.T + nzc ** 3 + 16) * 2.0 ** -53
        arrs = dict(
            gsize=gsize, gcoord=gcoord, gnkeys=gnkeys, gkeys=gkeys, inv=np.ascontiguousarray(inv),
            wr=np.ascontiguousarray(w.real), wi=np.ascontiguousarray(w.imag), ent_start=start, wptr=wptr,
            widx=cols.astype(np.int32), wval=np.ascontiguousarray(W[rows, cols]),
            pi=np.array([i for i, _ in H.pairs], np.int32), pj=np.array([j for _, j in H.pairs], np.int32),
            ki=H.ki.astype(np.int32), li=H.li.astype(np.int32), kk=np.array(H.kk, np.int32),
            ck=np.ascontiguousarray(H.ck, float),
            mw0=np.ascontiguousarray(H.mom_w[0], float), mw1=np.ascontiguousarray(H.mom_w[1], float),
            mw3=np.ascontiguousarray(H.mom_w[3], float), me0=np.ascontiguousarray(H.mom_rr[0], float),
            me1=np.ascontiguousarray(H.mom_rr[1], float), me2=np.ascontiguousarray(H.mom_rr[2], float),
            const_rad=np.ascontiguousarray(H.const_rad, float), weight_k=np.ascontiguousarray(H.weight_k, float))
        self.arrs = arrs
        fields = {}
        for name, a in arrs.items():
            fields[name] = _ptr(a, ctypes.c_int if a.dtype == np.int32 else ctypes.c_double)
        self.model = _Model(n=n, nz=nz, ne=H.ne, T=H.T, np=len(H.k_pairs), ng=len(H.groups), D=self.D,
                            infl=infl, **fields)
        self.H = H

    def tables(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """e^{imc_k} for |m| <= D_k (arb, 128 bits, elgen.proof.trig_box), as b x nz x (2D + 1) real and imaginary
        parts (column m + D)."""
        b, nz, D = c.shape[0], self.nz, self.D
        tab = np.zeros((b, nz, 2 * D + 1), dtype=complex)
        H = self.H
        for k in range(nz):
            Dk = int(H.D[k])
            for i in range(b):
                tab[i, k, D - Dk:D + Dk + 1] = H._table(k, float(c[i, k]))
        return np.ascontiguousarray(tab.real), np.ascontiguousarray(tab.imag)

    def taylor(self, c: np.ndarray, r: np.ndarray):
        """(ub, score, λ_max(H(c))) for boxes with centres c and half-widths r (b x nz)."""
        b = c.shape[0]
        tr, ti = self.tables(c)
        r = np.ascontiguousarray(r, float)
        ub = np.empty(b)
        score = np.empty((b, self.nz))
        lam = np.empty(b)
        rc = library().trig_taylor(ctypes.byref(self.model), b, _ptr(r, ctypes.c_double), _ptr(tr, ctypes.c_double),
                                   _ptr(ti, ctypes.c_double), _ptr(ub, ctypes.c_double),
                                   _ptr(score, ctypes.c_double), _ptr(lam, ctypes.c_double))
        if rc != 0:
            raise RuntimeError(f"the proof kernel refused the problem (code {rc})")
        return ub, score, lam
