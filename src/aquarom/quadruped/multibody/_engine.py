"""MuJoCo's C entry points and ``mjData`` field offsets, for the fused compiled loop.

The fused loop (:func:`~._kernels.run_fused`) steps MuJoCo from compiled code, without
returning to Python between steps: it calls ``mj_step1``, ``mj_step2`` (or its stages before the
constraint solver: ``mj_fwdActuation``, ``mj_fwdAcceleration``, ``mj_sensorAcc``, ``mj_checkAcc``),
``mj_fullM`` and ``mj_integratePos`` of the very library the Python bindings loaded (the shared object in
the ``mujoco`` package, opened again by :mod:`ctypes`: the same loaded copy), by address,
on the bindings' own ``mjModel`` / ``mjData`` (their ``_address``).

Per step it also reads four ``mjData`` fields the bindings expose only as Python
attributes: ``nefc`` and the arena pointers ``efc_J``, ``efc_D``, ``efc_aref`` (their values
move with the number of constraints). Their byte offsets are found on the live struct, not assumed:
the pointer block is located by the value of ``qpos``'s pointer (``d.qpos``'s buffer
address), the field order comes from the bindings' own header description
(:mod:`mujoco.introspect`), and each offset is checked against the bindings' values
(``d.efc_J``'s address, ``d.nefc``, ``d.ne``, ``d.nJ``). Anything that does not check
out makes :func:`engine_table` return ``None``, and the loop falls back to stepping from
Python (the same kernels, the same results; slower).
"""

from __future__ import annotations

import ctypes
import glob
import os
from typing import Any

import numpy as np

__all__ = ["engine_table", "ENGINE_FIELDS"]

#: the entries of the int64 table :func:`engine_table` returns, in order
ENGINE_FIELDS: tuple[str, ...] = (
    "mj_step1",
    "mj_step2",
    "mj_fullM",
    "mj_integratePos",
    "model",
    "data",
    "off_efc_J",
    "off_efc_D",
    "off_nefc",
    "mj_subtreeVel",
    "off_warning",
    "mj_fwdActuation",
    "mj_fwdAcceleration",
    "mj_sensorAcc",
    "mj_checkAcc",
    "off_efc_aref",
)
#: the entry points :func:`engine_table` looks up, in the table's order
_FUNCTIONS = ("mj_step1", "mj_step2", "mj_fullM", "mj_integratePos", "mj_subtreeVel") + ENGINE_FIELDS[11:15]

_LIB: list[Any] = []
#: offsets found once per process (the same library: the same struct layout), re-checked on each use
_CACHE: dict[str, int] = {}


def _library(mujoco: Any) -> Any:
    """The MuJoCo shared library the bindings use, opened by ctypes (``None`` if not found)."""
    if _LIB:
        return _LIB[0]
    lib = None
    here = os.path.dirname(mujoco.__file__)
    for pattern in ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll"):
        for path in sorted(glob.glob(os.path.join(here, pattern))):
            try:
                lib = ctypes.CDLL(path)
                break
            except OSError:
                continue
        if lib is not None:
            break
    _LIB.append(lib)
    return lib


def _u64(addr: int) -> int:
    return int(ctypes.c_uint64.from_address(addr).value)


def _i32(addr: int) -> int:
    return int(ctypes.c_int32.from_address(addr).value)


def _offsets(mujoco: Any, d: Any) -> tuple[int, int, int, int] | None:
    """Byte offsets of ``efc_J``, ``efc_D``, ``efc_aref`` (pointers) and ``nefc`` (int) in the live ``mjData``, checked."""
    try:
        from mujoco.introspect import structs
    except ImportError:  # pragma: no cover - bindings without the header description
        return None
    fields = [f.name for f in structs.STRUCTS["mjData"].fields]
    types = {f.name: str(getattr(f, "type", "")) for f in structs.STRUCTS["mjData"].fields}
    need = ("qpos", "efc_J", "efc_D", "efc_aref", "ncon", "nefc", "ne", "nJ")
    if any(n not in fields for n in need):
        return None
    base = int(d._address)
    qpos_ptr = int(d.qpos.ctypes.data)
    off_qpos = _CACHE.get("off_qpos")
    if off_qpos is None or _u64(base + off_qpos) != qpos_ptr:
        off_qpos = None
        # read in blocks of 512 bytes: qpos's pointer field is reached first, and more than 512 bytes
        # of the struct's pointer block follow it, so no read leaves the struct
        for start in range(0, 1 << 20, 512):
            words = np.frombuffer(ctypes.string_at(base + start, 512), dtype=np.uint64)
            hit = np.flatnonzero(words == np.uint64(qpos_ptr))
            if hit.size:
                off_qpos = start + 8 * int(hit[0])
                break
        if off_qpos is None:
            return None
    # efc_J, efc_D: the first pointer fields after qpos's holding the bindings' addresses of d.efc_J,
    # d.efc_D (the bindings' header description can be a few fields off the compiled struct: the
    # distance between the two is checked against it instead, and the values again below)
    if int(d.nefc) <= 0:
        return None
    offs = []
    for name in ("efc_J", "efc_D", "efc_aref"):
        target = np.uint64(int(getattr(d, name).ctypes.data))
        found = None
        for start in range(off_qpos, off_qpos + 8 * (len(fields) - fields.index("qpos")), 8):
            if _u64(base + start) == int(target):
                found = start
                break
        if found is None:
            return None
        offs.append(found)
    for name, off in (("efc_D", offs[1]), ("efc_aref", offs[2])):
        if off - offs[0] != 8 * (fields.index(name) - fields.index("efc_J")):
            return None
    if any("*" not in types[f] for f in fields[fields.index("efc_J") : fields.index("efc_aref") + 1]):
        return None
    # nefc: in the header, the run of ints (ncon, ne, nf, nl, nefc, nJ), found by its values
    order = ("ncon", "ne", "nf", "nl", "nefc", "nJ")
    i0 = fields.index("ncon")
    if fields[i0 : i0 + 6] != list(order):
        return None
    want = np.array([int(getattr(d, n)) for n in order], dtype=np.int32)
    off_nefc = _CACHE.get("off_nefc")
    if off_nefc is None or _i32(base + off_nefc) != int(d.nefc):
        head = np.frombuffer(ctypes.string_at(base, off_qpos), dtype=np.int32)
        win = np.lib.stride_tricks.sliding_window_view(head, 6)
        hits = np.flatnonzero((win == want).all(axis=1))
        if len(hits) != 1:
            return None
        off_nefc = 4 * int(hits[0]) + 16
    if _i32(base + off_nefc - 12) != int(d.ne) or _i32(base + off_nefc + 4) != int(d.nJ):
        return None
    _CACHE.update(off_qpos=off_qpos, off_nefc=off_nefc)
    return offs[0], offs[1], offs[2], off_nefc


def _warning_offset(d: Any, off_qpos: int) -> int | None:
    """Byte offset of ``warning[0]`` (``mjWarningStat {int lastinfo; int number;}``) in the live ``mjData``.

    Found by writing distinct marks into the counters through the bindings, searching the header for
    them and putting the counters back.
    """
    off = _CACHE.get("off_warning")
    n = len(d.warning)
    saved = [(int(d.warning[i].lastinfo), int(d.warning[i].number)) for i in range(n)]
    marks = [0x51A70000 + 17 * i for i in range(n)]
    try:
        for i in range(n):
            d.warning[i].number = marks[i]
        base = int(d._address)
        if off is None or any(_i32(base + off + 8 * i + 4) != marks[i] for i in range(n)):
            head = np.frombuffer(ctypes.string_at(base, off_qpos), dtype=np.int32)
            hits = np.flatnonzero(head == np.int32(marks[0]))
            good = [
                4 * int(h) - 4
                for h in hits
                if int(h) + 2 * (n - 1) < head.size and all(int(head[h + 2 * i]) == marks[i] for i in range(n))
            ]
            if len(good) != 1:
                return None
            off = good[0]
    finally:
        for i in range(n):
            d.warning[i].lastinfo, d.warning[i].number = saved[i]
    _CACHE["off_warning"] = off
    return off


def engine_table(physics: Any) -> np.ndarray | None:
    """The int64 table of :data:`ENGINE_FIELDS` for ``physics`` (after ``mj_forward``), or ``None``.

    ``None`` (the loop then steps from Python) when the shared library, its entry points or
    the ``mjData`` offsets cannot be found and checked, or when the Jacobian is sparse
    (the kernels read ``efc_J`` dense).
    """
    mujoco = physics.mujoco
    m, d = physics.model, physics.data
    if int(d.nJ) != int(d.nefc) * int(m.nv):  # sparse constraint Jacobian: not the dense layout
        return None
    lib = _library(mujoco)
    if lib is None:
        return None
    try:
        fns = [ctypes.cast(getattr(lib, n), ctypes.c_void_p).value for n in _FUNCTIONS]
    except AttributeError:
        return None
    offs = _offsets(mujoco, d)
    if offs is None or any(f is None for f in fns):
        return None
    off_warning = _warning_offset(d, _CACHE["off_qpos"])
    if off_warning is None:
        return None
    off_j, off_d, off_aref, off_nefc = offs
    return np.array(
        [*fns[:4], int(m._address), int(d._address), off_j, off_d, off_nefc, fns[4], off_warning, *fns[5:], off_aref],
        dtype=np.int64,
    )
