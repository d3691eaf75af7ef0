"""Sum pytest JUnit XML reports into one closing line: 'N passed, N failed, N skipped'."""

import sys
import xml.etree.ElementTree as ET
from pathlib import Path


def main(paths):
    passed = failed = skipped = 0
    for path in paths:
        if not Path(path).is_file():
            print(f"{Path(path).stem}: no report (the tier did not run)")
            failed += 1
            continue
        for suite in ET.parse(path).getroot().iter("testsuite"):
            tests = int(suite.get("tests", 0))
            fail = int(suite.get("failures", 0)) + int(suite.get("errors", 0))
            skip = int(suite.get("skipped", 0))
            print(f"{Path(path).stem}: {tests - fail - skip} passed, {fail} failed, {skip} skipped")
            passed += tests - fail - skip
            failed += fail
            skipped += skip
    print(f"{passed} passed, {failed} failed, {skipped} skipped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
