"""Hydrodynamic coefficient tables (:doc:`/physics/hydrodynamics`).

:class:`CoefficientTable`: the six coefficients ``[CD, CL, CSF, Croll, Cpitch, Cyaw]`` over the
five condition parameters ``(alpha, beta, speed, yaw_rate, rudder)``, read from a CSV whose ``#``
header is TOML (provenance, frame, force axes, rudder input, moment reference). Tables given in
another analysis frame (the thesis's: body axes rotated 180 deg about y, i.e. x aft, z up) or with
body-axis forces are converted to the body frame on load, with the wind <-> body axis conversions
of the force coefficients (:func:`wind_to_body_matrix`, :func:`wind_to_body`, :func:`body_to_wind`).
"""

from __future__ import annotations

import hashlib
import io
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

COEFFICIENTS = ("CD", "CL", "CSF", "Croll", "Cpitch", "Cyaw")
CONDITIONS = ("alpha_rad", "beta_rad", "speed_m_s", "yaw_rate_rad_s", "rudder_rad")
# Axis signs of supported analysis frames relative to the body frame (x fwd, y stbd, z down).
FRAMES = {"body_frd": (1.0, 1.0, 1.0), "geometry_rot_y180": (-1.0, 1.0, -1.0)}
FORCE_AXES = ("wind", "body")
RUDDER_INPUTS = ("deflection", "angle_of_attack")


@dataclass(frozen=True)
class CoefficientTable:
    """Coefficients ``outputs (N, 6)`` at conditions ``inputs (N, 5)`` with their metadata."""

    inputs: np.ndarray
    outputs: np.ndarray
    frame: str = "body_frd"
    force_axes: str = "wind"
    rudder_input: str = "deflection"
    moment_reference_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    provenance: dict = field(default_factory=dict)

    def __post_init__(self):
        inp = np.asarray(self.inputs, dtype=float)
        out = np.asarray(self.outputs, dtype=float)
        if inp.ndim != 2 or inp.shape[1] != 5:
            raise ValueError(f"table.inputs: expected shape (N, 5) {CONDITIONS}, got {inp.shape}")
        if out.shape != (inp.shape[0], 6):
            raise ValueError(f"table.outputs: expected shape ({inp.shape[0]}, 6) {COEFFICIENTS}, got {out.shape}")
        for name, arr, cols in (("inputs", inp, CONDITIONS), ("outputs", out, COEFFICIENTS)):
            bad = ~np.isfinite(arr)
            if bad.any():
                row, col = np.argwhere(bad)[0]
                raise ValueError(f"table.{name}: {int(bad.sum())} non-finite entries, first at row "
                                 f"{row} column {cols[col]!r}; every entry must be finite")
        if np.any(inp[:, 2] <= 0.0):
            raise ValueError("table.inputs: speed_m_s must be in (0, inf) on every row")
        if self.frame not in FRAMES:
            raise ValueError(f"table.frame: {self.frame!r} is not one of {list(FRAMES)}")
        if self.force_axes not in FORCE_AXES:
            raise ValueError(f"table.force_axes: {self.force_axes!r} is not one of {list(FORCE_AXES)}")
        if self.rudder_input not in RUDDER_INPUTS:
            raise ValueError(f"table.rudder_input: {self.rudder_input!r} is not one of {list(RUDDER_INPUTS)}")
        inp.setflags(write=False)
        out.setflags(write=False)
        object.__setattr__(self, "inputs", inp)
        object.__setattr__(self, "outputs", out)
        object.__setattr__(self, "moment_reference_m", tuple(float(v) for v in self.moment_reference_m))

    # file format: '#' lines are a TOML header, then a CSV with named columns
    @classmethod
    def read_csv(cls, path: str | Path) -> CoefficientTable:
        text = Path(path).read_text()
        header_lines = [ln[1:].strip() for ln in text.splitlines() if ln.startswith("#")]
        try:
            header = tomllib.loads("\n".join(header_lines))
        except tomllib.TOMLDecodeError as e:
            raise ValueError(f"{path}: the '#' header is not valid TOML: {e}") from e
        body = "\n".join(ln for ln in text.splitlines() if ln and not ln.startswith("#"))
        names = body.splitlines()[0].split(",")
        missing = [c for c in CONDITIONS if c not in names]
        if header.get("force_axes", "wind") == "body":
            wanted = ("CX", "CY", "CZ", "Croll", "Cpitch", "Cyaw")
        else:
            wanted = COEFFICIENTS
        missing += [c for c in wanted if c not in names]
        if missing:
            raise ValueError(f"{path}: missing columns {missing}")
        data = np.loadtxt(io.StringIO(body), delimiter=",", skiprows=1, ndmin=2)
        col = {n: i for i, n in enumerate(names)}
        return cls(
            inputs=data[:, [col[c] for c in CONDITIONS]],
            outputs=data[:, [col[c] for c in wanted]],
            frame=header.get("frame", "body_frd"),
            force_axes=header.get("force_axes", "wind"),
            rudder_input=header.get("rudder_input", "deflection"),
            moment_reference_m=tuple(header.get("moment_reference_m", (0.0, 0.0, 0.0))),
            provenance=header.get("provenance", {}),
        )

    def write_csv(self, path: str | Path) -> None:
        prov = "\n".join(f"# {k} = {_toml_value(v)}" for k, v in self.provenance.items())
        out_names = ("CX", "CY", "CZ", "Croll", "Cpitch", "Cyaw") if self.force_axes == "body" else COEFFICIENTS
        lines = [
            "## kite_env hydrodynamic coefficient table; the '#' lines are a TOML header",
            "## units: angles rad, speed m/s, yaw rate rad/s; coefficients per qbar S (forces), "
            "qbar S b (roll, yaw), qbar S c (pitch)",
            f'# frame = "{self.frame}"',
            f'# force_axes = "{self.force_axes}"',
            f'# rudder_input = "{self.rudder_input}"',
            f"# moment_reference_m = {list(self.moment_reference_m)}",
            "# [provenance]",
            prov,
            ",".join(CONDITIONS + out_names),
        ]
        rows = np.column_stack([self.inputs, self.outputs])
        buf = io.StringIO()
        np.savetxt(buf, rows, delimiter=",", fmt="%.9g")
        Path(path).write_text("\n".join(ln for ln in lines if ln) + "\n" + buf.getvalue())

    def to_body_frame(self) -> CoefficientTable:
        """The same table in the body frame with wind-axis forces (what the fit takes)."""
        sx, sy, sz = FRAMES[self.frame]
        inp = self.inputs.copy()
        inp[:, 3] *= sz          # yaw rate about the table's z axis
        inp[:, 4] *= sz          # rudder deflection about its hinge, along z
        out = self.outputs.copy()
        out[:, 3] *= sx
        out[:, 4] *= sy
        out[:, 5] *= sz
        if self.force_axes == "body":
            f_body = out[:, 0:3] * np.array([sx, sy, sz])
            out[:, 0:3] = body_to_wind(f_body, inp[:, 0], inp[:, 1])
        else:
            out[:, 2] *= sy
        ref = tuple(np.array(self.moment_reference_m) * np.array([sx, sy, sz]))
        return CoefficientTable(inp, out, "body_frd", "wind", self.rudder_input, ref, dict(self.provenance))

    def from_body_frame(self, frame: str, force_axes: str) -> CoefficientTable:
        """Express a body-frame, wind-axis table in another frame and force axes."""
        if self.frame != "body_frd" or self.force_axes != "wind":
            raise ValueError("from_body_frame: the table must be in frame body_frd with wind force axes")
        if frame not in FRAMES:
            raise ValueError(f"frame: {frame!r} is not one of {list(FRAMES)}")
        sx, sy, sz = FRAMES[frame]
        inp = self.inputs.copy()
        inp[:, 3] *= sz
        inp[:, 4] *= sz
        out = self.outputs.copy()
        out[:, 3] *= sx
        out[:, 4] *= sy
        out[:, 5] *= sz
        if force_axes == "body":
            out[:, 0:3] = wind_to_body(out[:, 0:3], self.inputs[:, 0], self.inputs[:, 1]) * np.array([sx, sy, sz])
        else:
            out[:, 2] *= sy
        ref = tuple(np.array(self.moment_reference_m) * np.array([sx, sy, sz]))
        return CoefficientTable(inp, out, frame, force_axes, self.rudder_input, ref, dict(self.provenance))

    def sha256(self) -> str:
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(self.inputs).tobytes())
        h.update(np.ascontiguousarray(self.outputs).tobytes())
        h.update(f"{self.frame}|{self.force_axes}|{self.rudder_input}|{self.moment_reference_m}".encode())
        return h.hexdigest()


def _toml_value(v) -> str:
    """A TOML literal of a str, number, bool, list or dict (inline table)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to a TOML header")


def wind_to_body_matrix(alpha, beta) -> np.ndarray:
    """``C_wb``: wind-axis components to body-axis components, shape (..., 3, 3)."""
    alpha, beta = np.broadcast_arrays(np.asarray(alpha, dtype=float), np.asarray(beta, dtype=float))
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    z = np.zeros_like(ca)
    return np.stack([
        np.stack([ca * cb, -ca * sb, -sa], -1),
        np.stack([sb, cb, z], -1),
        np.stack([sa * cb, -sa * sb, ca], -1),
    ], -2)


def wind_to_body(cd_cl_csf, alpha, beta):
    """``[CD, CL, CSF]`` to body-axis force coefficients ``[CX, CY, CZ]``."""
    w = np.stack([-cd_cl_csf[:, 0], cd_cl_csf[:, 2], -cd_cl_csf[:, 1]], -1)
    return np.einsum("nij,nj->ni", wind_to_body_matrix(alpha, beta), w)


def body_to_wind(cxyz, alpha, beta):
    """Body-axis force coefficients ``[CX, CY, CZ]`` to ``[CD, CL, CSF]`` (the inverse of
    :func:`wind_to_body`)."""
    w = np.einsum("nji,nj->ni", wind_to_body_matrix(alpha, beta), cxyz)
    return np.stack([-w[:, 0], -w[:, 2], w[:, 1]], -1)
