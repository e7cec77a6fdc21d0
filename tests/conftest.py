"""Shared test set-up: tests/ on the import path for the independent references."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
