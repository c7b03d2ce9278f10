"""`python -m blindgrasp ...`: the same command line as `blindgrasp ...`."""
from .cli import entry

entry()
