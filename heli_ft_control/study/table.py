"""The tidy table of a study's rows: a typed pyarrow Table, written as runs.parquet and runs.csv
(column order and types: docs/STUDY.md)."""
from __future__ import annotations

import csv
import json
from pathlib import Path

from heli_ft_control import __version__
from heli_ft_control.metrics import LIMIT_COUNTS, row_columns
from heli_ft_control.schema import Param
from heli_ft_control.study.spec import Study


def _arrow_type(param: Param):
    import pyarrow as pa
    return {"bool": pa.bool_(), "int": pa.int64(), "float": pa.float64(), "str": pa.string()}.get(
        param.kind, pa.list_(pa.float64()))


def table(study: Study, rows: list[dict]):
    """The tidy pyarrow Table of the rows (documented column order and types)."""
    import pyarrow as pa
    fields = [pa.field("cell", pa.int64())]
    fields += [pa.field(n, _arrow_type(study.param_of(n))) for n in study.sweep_names]
    fields += [pa.field("seed_set", pa.string()), pa.field("seed", pa.int64()), pa.field("controller", pa.string()),
               pa.field("end_time", pa.float64())]
    for c in row_columns():
        t = (pa.bool_() if c == "diverged" else pa.string() if c == "divergence_reason"
             else pa.int64() if c in LIMIT_COUNTS else pa.float64())
        fields.append(pa.field(c, t))
    schema = pa.schema(fields, metadata={"heli_ft_control.study": study.name,
                                         "heli_ft_control.version": __version__})
    cols = {f.name: [r[f.name] for r in rows] for f in fields}
    return pa.Table.from_pydict(cols, schema=schema)


def _csv_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return json.dumps(list(v))
    return v


def write_tables(study: Study, rows: list[dict], out: Path) -> list[Path]:
    import pyarrow.parquet as pq
    tbl = table(study, rows)
    pq.write_table(tbl, out / "runs.parquet")
    with open(out / "runs.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        cols = tbl.column_names
        w.writerow(cols)
        for r in rows:
            w.writerow([_csv_value(r[c]) for c in cols])
    return [out / "runs.parquet", out / "runs.csv"]

