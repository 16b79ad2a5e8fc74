"""The body's share of every depth EXR in a folder (depth > 0), read back from disk.

Both the peer's and pdhuman's files are checked with it, so neither is timed on empty frames:
    python depth_coverage.py DEPTH_FOLDER   ->  {"files": 100, "mean": 0.114, "min": 0.013}
"""

import json
import sys
from pathlib import Path

import OpenEXR


def mask_coverage(depth_folder):
    files = sorted(Path(depth_folder).glob("*.exr"))
    if not files:
        raise FileNotFoundError(f"no .exr files in {depth_folder}")
    fractions = []
    for path in files:
        with OpenEXR.File(str(path)) as exr:
            depth = next(iter(exr.channels().values())).pixels
        fractions.append(float((depth > 0).mean()))
    return {"files": len(files), "mean": sum(fractions) / len(fractions), "min": min(fractions)}


if __name__ == "__main__":
    print(json.dumps(mask_coverage(sys.argv[1])))
