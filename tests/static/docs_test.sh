#!/usr/bin/env bash
# The documentation holds (docs/testing.md):
#   - README.md is a front page: at most 250 lines;
#   - every docs/<page>.md and docs/<page>.md#<anchor> that the tree cites
#     exists (anchors as GitHub makes them from the page's headings);
#   - nothing refers to a path outside the repository (the team's shared folder);
#   - no development history: "session" only as DDS-Security's session keys;
#   - the generated pages match their generators (tools/gen_docs.py,
#     tools/gen_results.py);
#   - the tests docs/testing.md marks "shares" are those ctest runs beside another.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
build_dir="${BUILD_DIR:-$root/build}"
cd "$root"
fail=0
bad() { echo "FAIL: $*"; fail=1; }

lines=$(wc -l < README.md)
[ "$lines" -le 250 ] || bad "README.md has $lines lines (at most 250)"

mapfile -t files < <(git ls-files 2>/dev/null || find . -type f -not -path './build/*' -not -path './.git/*' | sed 's|^\./||')
text_files=()
for f in "${files[@]}"; do
  case "$f" in *.png|*.mcap|*.json) continue ;; esac
  [ -f "$f" ] && text_files+=("$f")
done

python3 - "${text_files[@]}" <<'PY' || fail=1
import os, re, sys
files = sys.argv[1:]
def slug(heading):
    s = heading.strip().lower()
    s = re.sub(r"[^\w\- ]", "", s)
    return s.replace(" ", "-")
anchors = {}
def anchors_of(page):
    if page not in anchors:
        a = set()
        in_code = False
        for line in open(page, errors="replace"):
            if line.startswith("```"): in_code = not in_code
            m = re.match(r"^#{1,6} (.+)", line)
            if m and not in_code: a.add(slug(m.group(1)))
        anchors[page] = a
    return anchors[page]
ok = True
cite = re.compile(r"(?<![\w/.])(docs/[\w\-/]+\.md)(?:#([\w\-]+))?")
link = re.compile(r"\]\(((?:docs/)?[\w\-/]+\.md)(?:#([\w\-]+))?\)")
for f in files:
    text = open(f, errors="replace").read()
    base = os.path.dirname(f)
    found = [(p, a) for p, a in cite.findall(text)]
    for p, a in link.findall(text):  # relative links inside docs/
        found.append((os.path.normpath(os.path.join(base, p)) if not p.startswith("docs/") else p, a))
    for page, anchor in found:
        if not os.path.isfile(page):
            print(f"FAIL: {f} cites {page}, which does not exist"); ok = False
        elif anchor and anchor not in anchors_of(page):
            print(f"FAIL: {f} cites {page}#{anchor}: no such heading"); ok = False
    outside = ("../" + "shared", "ARCHITECTURE" + ".md")  # spelled apart: this file names no outside path itself
    if any(o in text for o in outside):
        print(f"FAIL: {f} refers to a file outside the repository ({', '.join(outside)})"); ok = False
    for i, line in enumerate(text.splitlines(), 1):
        if re.search(r"\bsessions?\b", line, re.I) and not re.search(r"session key|key per session|session_key|SessionKey|sessions? (of|in) DDS-Security", line, re.I):
            print(f"FAIL: {f}:{i}: 'session' outside DDS-Security's session keys: {line.strip()[:100]}"); ok = False
sys.exit(0 if ok else 1)
PY

if [ -x "$build_dir/quadsim" ]; then
  python3 tools/gen_docs.py --build "$build_dir" --check || fail=1
  python3 tools/gen_results.py --build "$build_dir" --check || fail=1
else
  bad "no quadsim in $build_dir: the generated pages were not checked"
fi
# The tests that may run beside another (CMakeLists.txt, quad_integration_test SHARED: a stack slot)
# are the ones docs/testing.md marks "shares".
if [ -f "$build_dir/CTestTestfile.cmake" ]; then
  python3 - "$build_dir" <<'PY' || fail=1
import json, re, subprocess, sys
listing = json.loads(subprocess.run(["ctest", "--test-dir", sys.argv[1], "--show-only=json-v1"],
                                    capture_output=True, text=True, check=True).stdout)
shared = {t["name"] for t in listing["tests"] if any(p["name"] == "RESOURCE_GROUPS" for p in t.get("properties", []))}
marked = set()
for line in open("docs/testing.md"):
    m = re.match(r"\| `([\w.:]+)` \|.*\|([^|]*)\|\s*$", line)
    if m and re.search(r"\bshares\b", m[2]): marked.add(m[1])
if not shared: print("FAIL: ctest lists no shared test"); sys.exit(1)
if shared != marked:
    print(f"FAIL: docs/testing.md marks 'shares' {sorted(marked - shared)} not shared, misses {sorted(shared - marked)}"); sys.exit(1)
PY
else
  bad "no ctest listing in $build_dir: the 'shares' marks were not checked"
fi
[ $fail -eq 0 ] && echo "ok   README within 250 lines, every cited page and anchor exists, no outside path, no history words, generated pages current, the \"shares\" marks ctest's"
exit $fail
