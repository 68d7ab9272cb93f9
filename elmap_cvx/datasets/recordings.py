"""Robot and writing recordings: RAIL (``.mat``, 3-D, metres), the UR5e recordings and 2-D writing
(HDF5)."""

from __future__ import annotations

import re

import numpy as np

from ..core.demonstration import Demonstration
from ..numerics.validate import existing_file, named_read_errors
from .readers import PathLike, _demo, _field, _h5_array, _loadmat, _open_h5, _struct_list


@named_read_errors("RAIL .mat")
def rail(path: PathLike) -> list[Demonstration]:
    """All demonstrations in one RAIL ``.mat`` file (one user of one skill).

    ``positions`` are ``pos`` (T, 3) in metres, ``times`` the struct's ``time`` (s), ``extras`` hold
    ``vel`` (m/s) and ``acc`` (m/s^2). ``obj`` (object poses, K x 7 with K != T) is not kept.
    Names are ``"rail:<skill>/<user>#<k>"`` with skill = parent folder, user = file stem.
    A ``dataset`` that is a single struct (not an array) gives a one-element list.

    Parameters
    ----------
    path : str or os.PathLike
        A RAIL ``.mat`` file, ``<skill>/<user>.mat``.

    Returns
    -------
    list of Demonstration
        Every demonstration of the file, positions (T, 3) [m], times [s].
    """
    p = existing_file(path)
    mat = _loadmat(p, ["dataset"])
    if "dataset" not in mat:
        raise ValueError(f"{p}: no variable 'dataset' (not a RAIL file)")
    label = f"rail:{p.parent.name}/{p.stem}"
    out = []
    for k, s in enumerate(_struct_list(mat["dataset"])):
        t = _field(s, "time", p, k).reshape(-1)
        pos = _field(s, "pos", p, k)
        if pos.ndim == 1:
            pos = pos[:, None]
        if pos.ndim != 2 or pos.shape[0] != t.shape[0]:
            raise ValueError(f"{p}: demonstration {k}: expected pos of shape (T={t.shape[0]}, d), got {pos.shape}")
        extras = {}
        for key in ("vel", "acc"):
            if hasattr(s, key):
                arr = _field(s, key, p, k)
                if arr.shape != pos.shape:
                    raise ValueError(
                        f"{p}: demonstration {k}: {key} has shape {arr.shape}, expected {pos.shape} like pos"
                    )
                extras[key] = arr
        out.append(_demo(p, pos, t, f"{label}#{k}", extras))
    if not out:
        raise ValueError(f"{p}: 'dataset' holds no demonstrations")
    return out


_DEMO_GROUP = re.compile(r"demo(\d+)")
_WRITING_KINDS: tuple[str, ...] = ("normalized", "smoothed", "unsmoothed")


def _ur5e_groups(h5) -> list[str]:
    """Names of the ``demoN`` groups of an open file, in numeric order of N."""
    import h5py

    names = [n for n in h5.keys() if _DEMO_GROUP.fullmatch(n) and isinstance(h5[n], h5py.Group)]
    return sorted(names, key=lambda n: int(n[len("demo") :]))  # every name matched _DEMO_GROUP above


@named_read_errors("UR5e HDF5")
def ur5e(path: PathLike) -> list[Demonstration]:
    """All ``demoN`` groups (N ascending) of a UR5e HDF5 recording.

    ``positions`` = ``tf_info/pos_rot_data[:3].T`` (T, 3), metres, robot DH base frame.
    ``times`` = ROS stamps ``time_info/time_data`` (2, T) as seconds + 1e-9 * nanoseconds, made
    relative to the first stamp (the subtraction is done on the integer parts first, so no precision
    is lost to the ~1.6e9 s epoch offset). Repeated stamps are kept (Demonstration allows
    non-decreasing times); a stamp earlier than its predecessor is a ValueError naming the sample.
    ``extras``: ``quaternion_xyzw`` (T, 4), ``joint_positions`` (T, 6) rad, and when present
    ``joint_effort`` (T, 6) N m, ``force`` (T, 3) N, ``torque`` (T, 3) N m.
    Names are ``"ur5e:<stem>/<group>"``.

    Parameters
    ----------
    path : str or os.PathLike
        A UR5e ``.h5`` recording.

    Returns
    -------
    list of Demonstration
        One demonstration per ``demoN`` group, **always a list** (a one-demo file gives one element):
        positions (T, 3) [m], times [s].
    """
    p = existing_file(path)
    out = []
    with _open_h5(p) as h5:
        groups = _ur5e_groups(h5)
        if not groups:
            raise ValueError(f"{p}: no demoN groups (top-level keys: {sorted(h5.keys())})")
        for g in groups:
            grp = h5[g]
            pr = _h5_array(grp, "tf_info/pos_rot_data", p)
            if pr.ndim != 2 or pr.shape[0] < 7:
                raise ValueError(f"{p}: {g}/tf_info/pos_rot_data must be (7, T), got {pr.shape}")
            T = pr.shape[1]
            if T == 0:
                raise ValueError(f"{p}: {g} holds no samples")
            td = _h5_array(grp, "time_info/time_data", p)
            if td.shape != (2, T):
                raise ValueError(f"{p}: {g}/time_info/time_data must be (2, T={T}), got {td.shape}")
            t = (td[0] - td[0, 0]) + 1e-9 * (td[1] - td[1, 0])
            back = np.flatnonzero(np.diff(t) < 0)
            if back.size:
                i = int(back[0]) + 1
                raise ValueError(
                    f"{p}: {g}: time stamp of sample {i} ({t[i]:.9f} s) is earlier than "
                    f"that of sample {i - 1} ({t[i - 1]:.9f} s); "
                    f"{back.size} backward step(s) in total"
                )
            extras = {"quaternion_xyzw": pr[3:7].T}
            optional = {
                "joint_positions": "joint_state_info/joint_positions",
                "joint_effort": "joint_state_info/joint_effort",
                "force": "gripper_info/force_data",
                "torque": "gripper_info/torque_data",
            }
            for key, loc in optional.items():
                if loc not in grp:
                    if key == "joint_positions":
                        raise ValueError(f"{p}: missing dataset {g}/{loc}")
                    continue
                arr = _h5_array(grp, loc, p)
                if arr.ndim != 2 or arr.shape[1] != T:
                    raise ValueError(f"{p}: {g}/{loc} must have T={T} columns, got shape {arr.shape}")
                extras[key] = arr.T
            out.append(_demo(p, pr[:3].T, t, f"ur5e:{p.stem}/{g}", extras))
    return out


@named_read_errors("HDF5")
def writing(path: PathLike, kind: str = "normalized", demo: int | None = None) -> list[Demonstration]:
    """Demonstrations of a 2-D writing HDF5 file, group ``<kind>/<k>/{t, x, y}``.

    ``kind``: ``"normalized"`` (dimensionless, 1000 samples), ``"smoothed"`` (pixels, 1000 samples)
    or ``"unsmoothed"`` (raw pixels, a few hundred samples at ~100 Hz). ``positions`` = (x, y), y as
    stored (screen coordinates). ``times`` are seconds from the first stamp; the raw stamps
    (milliseconds) are kept in ``extras["time_ms"]``. Demos come sorted numerically by ``k``;
    ``demo=k`` returns only that one (in a one-element list). Names are ``"writing:<stem>/<kind>#<k>"``.

    Parameters
    ----------
    path : str or os.PathLike
        A writing ``.h5`` file.
    kind : {'normalized', 'smoothed', 'unsmoothed'}
        Which group to read.
    demo : int, optional
        Only demonstration k (default: all).

    Returns
    -------
    list of Demonstration
        The demonstrations, positions (T, 2) in the group's unit, times [s].
    """
    import h5py

    p = existing_file(path)
    out = []
    with _open_h5(p) as h5:
        kinds = [n for n in h5.keys() if isinstance(h5[n], h5py.Group)]
        if kind not in kinds:
            raise ValueError(f"{p}: no kind {kind!r}; available: {', '.join(sorted(kinds)) or 'none'}")
        grp = h5[kind]
        keys = list(grp.keys())
        bad = [k for k in keys if not k.isdigit()]
        if bad:
            raise ValueError(f"{p}: {kind}/ has non-numeric demo keys {bad}")
        keys.sort(key=int)
        if not keys:
            raise ValueError(f"{p}: {kind}/ holds no demonstrations")
        if demo is not None:
            if isinstance(demo, bool) or not isinstance(demo, (int, np.integer)):
                raise ValueError(f"demo must be an integer index or None, got {demo!r}")
            wanted = [k for k in keys if int(k) == int(demo)]
            if not wanted:
                raise ValueError(f"{p}: {kind}/ has no demo {demo}; available: {', '.join(keys)}")
            keys = wanted
        for k in keys:
            sub = grp[k]
            t, x, y = (_h5_array(sub, n, p).reshape(-1) for n in ("t", "x", "y"))
            if not (t.shape == x.shape == y.shape):
                raise ValueError(f"{p}: {kind}/{k}: t, x, y have different lengths ({t.size}, {x.size}, {y.size})")
            times = (t - t[0]) * 1e-3 if t.size else t
            out.append(_demo(p, np.column_stack([x, y]), times, f"writing:{p.stem}/{kind}#{k}", {"time_ms": t}))
    return out
