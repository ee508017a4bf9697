"""Agent command line (built in the vehicle-side issue)."""
import sys


def main(argv: list[str] | None = None) -> int:
    print("agent: not built yet (see the boat-agent issue)", file=sys.stderr)
    return 2
