"""Printed Table I/II entries that disagree with ours beyond the print's precision (md + csv)."""

import logging

import pandas as pd
import yaml

from mechtemp.core import io, provenance
from mechtemp.theory import report as theory_report

sm = snakemake  # noqa: F821
logging.basicConfig(filename=sm.log[0], level=logging.INFO, format="%(asctime)s %(message)s")
# BaseLoader keeps every number as its printed string: the printed digits set the precision.
paper = yaml.load(open(sm.input.paper), Loader=yaml.BaseLoader)
frame = pd.concat(
    [
        theory_report.disagreements(paper["table1"]["rows"], 2, "I"),
        theory_report.disagreements(paper["table2"]["rows"], 3, "II"),
    ],
    ignore_index=True,
)
logging.info("%d disagreeing entries", len(frame))

attrs = provenance.provenance_attrs(
    {"theory": dict(sm.params.theory)}, [sm.input.paper], title="Printed Tables I-II vs this computation"
)
io.write_csv(frame, sm.output.csv, sidecar=attrs)
io.write_text(theory_report.disagreements_markdown(frame), sm.output.md)
