"""`python -m irmocap.cli ...`: the same commands as the `irmocap` script (for a venv whose bin/ is not
on PATH, or a source tree run with PYTHONPATH)."""

from irmocap.cli import main

main(prog_name="irmocap")
