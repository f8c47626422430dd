#!/usr/bin/env python3
"""Fails when a parity test (CTest label `parity`: tests/parity) did not run: skipped because its
fixture or ../shared/data is missing, or not run because a fixture it needs failed. A parity test
that did not run checks nothing, so CI must not pass with one.

    check_parity_ran.py BUILD_DIR JUNIT_XML

JUNIT_XML is CTest's report of the suite (`ctest --output-junit`, relative to BUILD_DIR).
"""
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET


def main():
    build, junit = sys.argv[1], sys.argv[2]
    listed = subprocess.run(["ctest", "--test-dir", build, "--show-only=json-v1", "-L", "parity"],
                            capture_output=True, text=True, check=True)
    parity = [t["name"] for t in json.loads(listed.stdout)["tests"]]
    if not parity:
        print("check_parity_ran: no test is labelled parity")
        return 1
    report = {c.get("name"): c for c in ET.parse(os.path.join(build, junit)).getroot().iter("testcase")}
    missing = []
    for name in parity:
        case = report.get(name)
        if case is None:
            missing.append(f"{name}: not in the report")
        elif case.get("status") == "notrun":
            skipped = case.find("skipped")
            why = skipped.get("message") if skipped is not None else ""
            out = (case.findtext("system-out") or "").strip().splitlines()
            missing.append(f"{name}: not run ({why}){': ' + out[-1] if out else ''}")
    for m in missing:
        print("parity test did not run:", m)
    if missing:
        print(f"check_parity_ran: {len(missing)} of {len(parity)} parity tests did not run")
        return 1
    print(f"check_parity_ran: all {len(parity)} parity tests ran")
    return 0


if __name__ == "__main__":
    sys.exit(main())
