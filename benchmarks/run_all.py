"""All benchmark figures as one JSON object (the same as ``exowalk bench``).

    python benchmarks/run_all.py [--quick] > bench.json
"""

import json
import sys

from exowalk.bench import run_all

if __name__ == "__main__":
    print(json.dumps(run_all(quick="--quick" in sys.argv[1:]), indent=2))
