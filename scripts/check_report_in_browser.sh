#!/usr/bin/env bash
# Opens an HTML report (hexforge regress/run --html OUTDIR) in a real headless browser and fails if
#   - the screenshot of the page is blank (pixel variance below a threshold), or
#   - any <img> of the page did not load (naturalWidth 0), counted in the browser's own DOM.
# Usage: scripts/check_report_in_browser.sh OUTDIR
# Needs Debian's chromium (apt-get install chromium) and python3; not part of the default test
# suite. The browser runs without network, sandbox, GPU, first-run or background services, in a
# throw-away profile.
set -euo pipefail

dir=${1:?usage: $0 OUTDIR (a folder with index.html)}
[ -f "$dir/index.html" ] || { echo "no $dir/index.html" >&2; exit 2; }
browser=${CHROMIUM:-/usr/bin/chromium}
[ -x "$browser" ] || { echo "no browser at $browser (apt-get install chromium)" >&2; exit 2; }
dir=$(cd "$dir" && pwd)

work=$(mktemp -d)
probe="$dir/.browser_check_$$.html"
trap 'rm -rf "$work" "$probe"' EXIT

flags=(--headless --no-sandbox --disable-gpu --disable-background-networking --disable-component-update
       --disable-sync --no-first-run --disable-extensions --hide-scrollbars --user-data-dir="$work/profile")

# 1. A copy of the page, next to it (same relative image paths), that writes the number of images
#    and of broken images into the DOM once everything has loaded.
python3 - "$dir/index.html" "$probe" <<'EOF'
import sys
page = open(sys.argv[1], encoding='utf-8').read()
probe = """<script>
window.addEventListener('load', function () {
  var imgs = document.images, broken = 0;
  for (var i = 0; i < imgs.length; ++i) if (!imgs[i].complete || imgs[i].naturalWidth === 0) ++broken;
  var d = document.createElement('div');
  d.id = 'hexforge-check';
  d.textContent = 'images=' + imgs.length + ' broken=' + broken;
  document.body.appendChild(d);
});
</script>
"""
assert '</body>' in page, 'no </body> in the page'
open(sys.argv[2], 'w', encoding='utf-8').write(page.replace('</body>', probe + '</body>', 1))
EOF
"$browser" "${flags[@]}" --virtual-time-budget=10000 --dump-dom "file://$probe" > "$work/dom.html" 2> "$work/dom.log" || true
line=$(grep -o 'images=[0-9]* broken=[0-9]*' "$work/dom.html" || true)
if [ -z "$line" ]; then
  echo "FAIL: the browser's DOM dump has no probe result (did the page load?)" >&2
  tail -5 "$work/dom.log" >&2
  exit 1
fi
images=${line#images=}; images=${images%% *}
broken=${line##*broken=}
echo "DOM: $images image(s), $broken broken"

# 2. A screenshot of the page itself; blank = (almost) one colour.
"$browser" "${flags[@]}" --window-size=1200,900 --virtual-time-budget=10000 --screenshot="$work/shot.png" \
  "file://$dir/index.html" > "$work/shot.log" 2>&1 || true
[ -s "$work/shot.png" ] || { echo "FAIL: no screenshot" >&2; tail -5 "$work/shot.log" >&2; exit 1; }
stats=$(python3 - "$work/shot.png" <<'EOF'
# A minimal PNG reader (8-bit greyscale/RGB/RGBA, not interlaced: what Chromium writes) and the
# variance and distinct colours of a sample of its pixels.
import struct, sys, zlib
data = open(sys.argv[1], 'rb').read()
assert data[:8] == b'\x89PNG\r\n\x1a\n', 'not a PNG'
pos, idat = 8, b''
while pos < len(data):
    n, kind = struct.unpack('>I4s', data[pos:pos + 8])
    body = data[pos + 8:pos + 8 + n]
    if kind == b'IHDR':
        w, h, depth, ctype, _, _, interlace = struct.unpack('>IIBBBBB', body)
    elif kind == b'IDAT':
        idat += body
    pos += 12 + n
assert depth == 8 and interlace == 0 and ctype in (0, 2, 6), 'unsupported PNG'
bpp = {0: 1, 2: 3, 6: 4}[ctype]
raw = zlib.decompress(idat)
stride = w * bpp
prev = bytearray(stride)
values, colours = [], set()
for y in range(h):
    f = raw[y * (stride + 1)]
    line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
    for i in range(stride):
        a = line[i - bpp] if i >= bpp else 0
        b = prev[i]
        c = prev[i - bpp] if i >= bpp else 0
        if f == 1: line[i] = (line[i] + a) & 255
        elif f == 2: line[i] = (line[i] + b) & 255
        elif f == 3: line[i] = (line[i] + (a + b) // 2) & 255
        elif f == 4:
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    prev = line
    if y % 4 == 0:
        for x in range(0, w, 4):
            px = tuple(line[x * bpp:x * bpp + min(bpp, 3)])
            colours.add(px)
            values.append(sum(px) / len(px))
mean = sum(values) / len(values)
var = sum((v - mean) ** 2 for v in values) / len(values)
print(f"{w} {h} {var:.1f} {len(colours)}")
EOF
)
read -r sw sh variance ncolours <<< "$stats"
echo "screenshot: ${sw}x${sh}, grey-level variance $variance, $ncolours distinct colours in the sample"

fail=0
if [ "$images" -eq 0 ]; then echo "note: the page has no images" >&2; fi
if [ "$broken" -ne 0 ]; then echo "FAIL: $broken of $images image(s) did not load" >&2; fail=1; fi
if python3 -c "import sys; sys.exit(0 if float('$variance') < 50 or int('$ncolours') < 8 else 1)"; then
  echo "FAIL: the screenshot is blank" >&2; fail=1
fi
[ $fail -eq 0 ] && echo "OK: $dir/index.html renders in $("$browser" --version 2>/dev/null | head -1)"
exit $fail
