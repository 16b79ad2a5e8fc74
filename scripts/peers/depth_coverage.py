"""Mean body fraction (depth > 0) of up to five depth EXRs spread over a folder, read from disk.

Both the peer and pdhuman's output are checked with it, so neither is timed on empty frames:
    python depth_coverage.py DEPTH_FOLDER   ->  prints the fraction, e.g. 0.21
"""

import sys
from pathlib import Path

import OpenEXR


def mask_coverage(depth_folder):
    files = sorted(Path(depth_folder).glob("*.exr"))
    if not files:
        raise FileNotFoundError(f"no .exr files in {depth_folder}")
    picks = sorted({0, len(files) // 4, len(files) // 2, 3 * len(files) // 4, len(files) - 1})
    fractions = []
    for index in picks:
        with OpenEXR.File(str(files[index])) as exr:
            depth = next(iter(exr.channels().values())).pixels
        fractions.append(float((depth > 0).mean()))
    return sum(fractions) / len(fractions)


if __name__ == "__main__":
    print(mask_coverage(sys.argv[1]))
