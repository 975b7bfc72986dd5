"""Identify the shipped robot ``crl-tdcr`` (src/tendoscope/data/crl-tdcr.toml) from the files of
the CRL development subset ONLY (issue 17): the static tension holds and the tip releases of
``ACQUISITION_1711_vicon-m10`` and, for the tendon compliance, the processed dynamic
development runs. Prints each parameter with its uncertainty and, with ``--write PATH``, the
robot file with its provenance (written atomically, ``tendoscope.fileio``; the path is
checked before the fit, so a bad one fails at once). The models and the fits are
:mod:`tendoscope.experiment.crl_identify` (the same as ``tendoscope identify --crl DIR --out FILE``).

The CRL dataset (github aGotelli/dataset_CR_dynamics) has NO licence: the script reads
../shared/data/crl-tdcr (or $TENDOSCOPE_CRL_DATA) and prints summary figures only.

    python benchmarks/crl_identify.py [--write src/tendoscope/data/crl-tdcr.toml] [--no-compliance] [--tension-delay S|auto]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from crl_before import data_dir  # noqa: E402

from tendoscope.errors import InputError  # noqa: E402
from tendoscope.experiment.crl_identify import identify_crl, robot_text  # noqa: E402
from tendoscope.fileio import atomic_write_text, check_output_file  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", help="write the robot file here")
    ap.add_argument("--no-compliance", action="store_true")
    ap.add_argument("--tension-delay", default="0", metavar="S|auto",
                    help="the dynamic runs' tension delay for the compliance fit (convert crl --tension-delay; "
                         "default 0, the shipped file)")
    a = ap.parse_args(argv)
    td = "auto" if a.tension_delay.strip().lower() == "auto" else float(a.tension_delay)
    try:
        if a.write:   # before the fit (minutes): a path fileio would refuse fails now
            check_output_file(a.write, "write")
        ident = identify_crl(data_dir(), compliance=not a.no_compliance, tension_delay=td)
        print("\n".join(ident.lines()))
        if a.write:
            atomic_write_text(a.write, robot_text(ident))
            print(f"wrote {a.write}")
    except InputError as e:
        print(f"crl_identify: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
