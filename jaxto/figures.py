"""jaxto's output files: headless matplotlib figures saved at one DPI, CSV tables of named columns, JSON."""
from __future__ import annotations

import csv
import io
import json

import numpy as np

DPI = 110          # dots per inch of every PNG jaxto writes
DECIMALS = 6       # decimals of a rounded CSV table (write_csv's `decimals`)


def subplots(*args, **kwargs):
    """``matplotlib.pyplot.subplots(*args, **kwargs)`` on the headless Agg backend: (figure, axes).

    matplotlib is imported here, when the first figure is drawn, not at ``import jaxto``."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt.subplots(*args, **kwargs)


def save(fig, path):
    """Lay out `fig` tightly, write it to `path` (a PNG at DPI dots per inch) and close it."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def _write_rows(fh, columns: dict, decimals):
    w = csv.writer(fh)
    w.writerow(columns)
    if decimals is None:
        values = (np.asarray(v).tolist() for v in columns.values())
    else:
        values = (np.round(np.asarray(v, np.float64), decimals).tolist() for v in columns.values())
    w.writerows(zip(*values))


def csv_text(columns: dict, decimals: int | None = None) -> str:
    """CSV of named columns: a header row of the names, then one row per index.

    columns: name → 1-D sequence, all of one length; decimals: None writes each value as it is
    (booleans as True/False), an int writes every value as a float rounded to that many decimals."""
    buf = io.StringIO()
    _write_rows(buf, columns, decimals)
    return buf.getvalue()


def write_csv(path, columns: dict, decimals: int | None = None):
    """Write `csv_text(columns, decimals)` to `path`."""
    with open(path, "w", newline="") as fh:
        _write_rows(fh, columns, decimals)


def write_json(path, obj, indent: int | None = 1):
    """Write `obj` (JSON-serialisable: dicts, lists, str, float, int, bool, None) to `path`."""
    with open(path, "w") as fh:
        json.dump(obj, fh, indent=indent)
