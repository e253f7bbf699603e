"""Record SurfaceTopography's reading of tests/data/datx/*.datx as the peer values the tests compare to.

Run once with a Python that has SurfaceTopography (not a test dependency: ~500 MB with its
MPI/FFT stack)::

    python -m venv /tmp/st && /tmp/st/bin/pip install surfacetopography==1.25.0
    /tmp/st/bin/python tools/peer_datx.py tests/data/datx/mx_layout.datx > tests/data/datx/peer.json

SurfaceTopography labels the stored array's first axis x (Gwyddion and Urushi: rows along y);
the values are recorded as stored, in metres, with the pitch of each array axis from its
physical sizes, so the comparison is free of the labelling.
"""

import hashlib
import json
import sys

import numpy as np
import SurfaceTopography


def main(path: str) -> None:
    t = SurfaceTopography.open_topography(path).topography()
    to_m = {"nm": 1e-9, "µm": 1e-6, "um": 1e-6, "mm": 1e-3, "m": 1.0}[t.unit]
    h = np.ma.filled(t.heights().astype(np.float64), np.nan) * to_m
    n0, n1 = t.nb_grid_pts
    s0, s1 = t.physical_sizes
    print(json.dumps({"peer": f"SurfaceTopography {SurfaceTopography.__version__}", "file": path.rsplit("/", 1)[-1],
                      "shape": [n0, n1], "pitch_per_axis_m": [s0 * to_m / n0, s1 * to_m / n1],
                      "n_invalid": int(np.isnan(h).sum()), "nansum_m": float(np.nansum(h)),
                      "sha256_float64": hashlib.sha256(np.ascontiguousarray(h).tobytes()).hexdigest()},
                     indent=1))


if __name__ == "__main__":
    main(sys.argv[1])
