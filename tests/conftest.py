"""Shared test set-up: the case texts of tests/case (`case_texts`) importable from every test folder."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "case"))
