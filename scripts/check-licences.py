"""List dependency licences and fail on GPL/AGPL (LGPL as one option of an OR is fine).

Run: cargo metadata --format-version 1 | python3 scripts/check-licences.py
"""
import json
import sys

bad = []
for p in json.load(sys.stdin)["packages"]:
    lic = p.get("license") or "NONE"
    options = [o.strip(" ()") for o in lic.replace("/", " OR ").split(" OR ")]
    if lic == "NONE" or all("GPL" in o for o in options):
        bad.append(f"{p['name']} {p['version']}: {lic}")
print("\n".join(bad) if bad else "all licences permissive")
sys.exit(1 if bad else 0)
