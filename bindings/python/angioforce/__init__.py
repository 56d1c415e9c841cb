"""angioforce: the haptic guidewire/catheter force engine, from Python.

Simulation(scenario, overrides={}) is one engine instance (docs/embedding.md, "Python");
angioforce.env holds the Gymnasium-style navigation environments. Units are SI (m, rad, s, N).
"""

from ._core import (  # noqa: F401
    INFO_NAMES,
    OBS_SIZE,
    TRACE_COLUMNS,
    InputError,
    Simulation,
    __version__,
    builtin_scenarios,
)


def read_trace_csv(path):
    """Reads a trace CSV written by `angioforce simulate` into a dict of numpy arrays keyed by
    the header's columns (an empty field, "not available", reads as NaN; contacts as int32)."""
    import numpy as np

    with open(path, "r", encoding="utf-8") as f:
        header = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    out = {}
    for j, name in enumerate(header):
        values = [r[j] for r in rows]
        if name == "contacts":
            out[name] = np.array([int(v) if v else 0 for v in values], dtype=np.int32)
        else:
            # float() of the shortest round-trip text gives back the exact double
            out[name] = np.array([float(v) if v else float("nan") for v in values])
    return out


__all__ = [
    "Simulation",
    "InputError",
    "TRACE_COLUMNS",
    "INFO_NAMES",
    "OBS_SIZE",
    "builtin_scenarios",
    "read_trace_csv",
    "__version__",
]
