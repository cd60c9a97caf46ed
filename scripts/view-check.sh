#!/usr/bin/env bash
# The attitude replay page (`estc view`, runtime/src/view/) in a real headless browser,
# Debian's chromium: the page loads without a console error, draws the attitudes it is
# given (roll/pitch/yaw and the airframe's axes read back from its `#status` element),
# screenshots at two times of different attitudes differ while two times of the same
# attitude give the same pixels, the truth ghost is drawn, the slider moves the
# airframe (the URL fragment `slider=K` sets it and fires its `input` event), playing
# advances the time at the chosen speed, an error-state estimate's σ are those of its
# rotation error δθ (in degrees, its attitude bound √(Σ var)), and `estc demo`'s page
# loads too.
# Usage: bash scripts/view-check.sh   (run by scripts/test.sh; needs chromium: it fails
# without it). VIEW_CHECK_KEEP=1 keeps the screenshots and pages (kept on failure too).
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v chromium >/dev/null; then
  echo "view-check: chromium is missing (apt-get install chromium)" >&2
  exit 1
fi
cargo build -p estc --quiet
estc="${CARGO_TARGET_DIR:-$PWD/target}/debug/estc"
work=$(mktemp -d)
failures=0
fail() { echo "view-check: FAIL: $*" >&2; failures=$((failures + 1)); }

# ---- data with known attitudes --------------------------------------------------
# 0–10 s yaw 0→90° (9°/s), 10–12 s held, 12–20 s roll 0→40° (5°/s) at yaw 90°, every
# 0.04 s: q = q_yaw ⊗ q_roll (Hamilton, scalar first), so C(q) = R1(roll) R3(yaw).
# The truth is the same motion with 5° more yaw; σ of each component shrinks with time.
attitudes() { # $1: yaw offset [°], $2: 1 for the quaternion's variance columns, 2 for an
  # error-state filter's (δθ's three, var_dtheta_q_0…2), 0 for none
  awk -v dyaw="$1" -v var="$2" 'BEGIN {
    d = atan2(0, -1) / 360
    printf "t,q_0,q_1,q_2,q_3,w_0,w_1,w_2"
    if (var == 1) printf ",var_q_0,var_q_1,var_q_2,var_q_3,var_w_0,var_w_1,var_w_2"
    if (var == 2) printf ",var_dtheta_q_0,var_dtheta_q_1,var_dtheta_q_2,var_w_0,var_w_1,var_w_2"
    printf "\n"
    for (k = 0; k <= 500; k++) {
      t = k * 0.04
      y = (t < 10 ? 9 * t : 90) + dyaw
      r = t < 12 ? 0 : 5 * (t - 12)
      cy = cos(y * d); sy = sin(y * d); cr = cos(r * d); sr = sin(r * d)
      printf "%.6f,%.9f,%.9f,%.9f,%.9f,0,0,0", t, cy * cr, cy * sr, sy * sr, sy * cr
      v = (1e-2 * exp(-t / 5)) ^ 2 + 1e-8
      if (var == 1) printf ",%.6e,%.6e,%.6e,%.6e,1,1,1", v, v, v, v
      if (var == 2) printf ",%.6e,%.6e,%.6e,1,1,1", v, v, v
      printf "\n"
    }
  }'
}
attitudes 0 1 >"$work/est.csv"
attitudes 5 0 >"$work/truth.csv"
attitudes 0 2 >"$work/est_es.csv"
"$estc" view "$work/est.csv" --truth "$work/truth.csv" -o "$work/view.html" >/dev/null
"$estc" view "$work/est_es.csv" -o "$work/view_es.html" >/dev/null

# ---- the browser ----------------------------------------------------------------
browser_flags=(--headless --no-sandbox --disable-gpu --disable-background-networking
  --disable-component-update --disable-sync --no-first-run --hide-scrollbars
  --window-size=800,600 --enable-logging=stderr --v=0)

# browse NAME FRAGMENT [PAGE] [BUDGET_MS]: $work/NAME.png, .dom (after the budget of
# virtual time), .err (the browser's log, console messages included).
browse() {
  local page="${3:-$work/view.html}"
  timeout 60 chromium "${browser_flags[@]}" --user-data-dir="$(mktemp -d -p "$work")" \
    --virtual-time-budget="${4:-300}" --screenshot="$work/$1.png" --dump-dom \
    "file://$page#$2" >"$work/$1.dom" 2>"$work/$1.err" || fail "$1: chromium failed"
  if grep -E "CONSOLE|Uncaught" "$work/$1.err" >&2; then fail "$1: console messages"; fi
  [ "$(attr "$1" errors)" = 0 ] || fail "$1: the page counted errors: $(attr "$1" errors)"
}

# attr NAME ATTRIBUTE: the value of data-ATTRIBUTE of #status in NAME's DOM.
attr() {
  grep -o '<div id="status"[^>]*>' "$work/$1.dom" | grep -o " data-$2=\"[^\"]*\"" \
    | cut -d'"' -f2 || true
}

# near NAME ATTRIBUTES EXPECTED TOLERANCE: the comma-separated attributes' values (each
# one or more comma-separated numbers), every component within TOLERANCE of EXPECTED's.
near() {
  local got="" a names
  IFS=, read -ra names <<<"$2"
  for a in "${names[@]}"; do got="${got:+$got,}$(attr "$1" "$a")"; done
  awk -v got="$got" -v want="$3" -v tol="$4" 'BEGIN {
    n = split(got, g, ","); m = split(want, w, ",")
    if (n != m) exit 1
    for (i = 1; i <= n; i++) if (g[i] == "" || g[i] - w[i] > tol || w[i] - g[i] > tol) exit 1
  }' || fail "$1: $2 = '$got', expected $3 ± $4"
}

same() { [ "$(attr "$1" canvas-hash)" = "$(attr "$2" canvas-hash)" ] && cmp -s "$work/$1.png" "$work/$2.png"; }

# The full page (panel and all) at 5 s, for the console and the read-outs.
browse page "t=5&paused&probe"
near page t 5 1e-6
near page yaw 45 0.01
near page roll,pitch 0,0 0.01
near page truth-yaw 50 0.01
near page error-deg 5 0.01
near page nose 0.7071,0.7071,0 2e-4
[ "$(attr page truth-shown)" = true ] || fail "page: no truth ghost drawn"
[ -n "$(attr page sd)" ] || fail "page: no σ shown"
[ "$(attr page sd-kind)" = quaternion ] || fail "page: σ kind '$(attr page sd-kind)'"

# An error-state estimate: three δθ σ, √v each at 5 s, the bound √(3v) in degrees (v as
# `attitudes` writes it), and no quaternion-component σ.
browse es "t=5&paused&probe" "$work/view_es.html"
[ "$(attr es sd-kind)" = rotation ] || fail "es: σ kind '$(attr es sd-kind)'"
es_v=$(awk 'BEGIN { printf "%.6e", (1e-2 * exp(-1)) ^ 2 + 1e-8 }')
es_sd=$(awk -v v="$es_v" 'BEGIN { s = sqrt(v); printf "%.6g,%.6g,%.6g", s, s, s }')
near es sd "$es_sd" 1e-6
near es sd-bound-deg "$(awk -v v="$es_v" 'BEGIN { printf "%.6f", sqrt(3 * v) * 45 / atan2(1, 1) }')" 1e-3
grep -q "δθ about body x" "$work/es.dom" || fail "es: the σ are not labelled as δθ"

# The canvas alone (`shot`): two times of different attitude, two of the same.
browse t5 "t=5&paused&shot&probe"
browse t16 "t=16&paused&shot&probe"
near t16 roll,pitch,yaw 20,0,90 0.01
near t16 nose 0,1,0 2e-4
near t16 right-wing -0.9397,0,0.3420 2e-4
browse t10_5 "t=10.5&paused&shot&probe"
browse t11_5 "t=11.5&paused&shot&probe"
browse t5_ghostless "t=5&paused&shot&probe&truth=0"
[ -n "$(attr t5 canvas-hash)" ] || fail "t5: no canvas hash"
same t5 t16 && fail "t5, t16: the same pixels for attitudes 45° apart"
same t10_5 t11_5 || fail "t10.5, t11.5: the same attitude drawn differently (not deterministic?)"
same t5 t5_ghostless && fail "t5: the truth ghost changes nothing"

# The slider: frame 125 (5 s) and 400 (16 s), set through its input event.
browse slider125 "paused&shot&probe&slider=125"
browse slider400 "paused&shot&probe&slider=400"
for s in slider125 slider400; do
  [ "$(attr $s source)" = slider ] || fail "$s: the time was not set by the slider"
done
near slider125 t,yaw 5,45 0.01
near slider400 t,roll,yaw 16,20,90 0.01
same slider125 slider400 && fail "slider: moving it from frame 125 to 400 does not change the picture"
same slider125 t5 || fail "slider: frame 125 is not drawn as t = 5 s"
same slider400 t16 || fail "slider: frame 400 is not drawn as t = 16 s"

# Playing from 1 s for 1 s of virtual time, at 1× and 4× (where the first frame falls
# varies by a tenth of a second: the bounds are loose).
browse play1 "t=1&speed=1" "$work/view.html" 1000
browse play4 "t=1&speed=4" "$work/view.html" 1000
[ "$(attr play1 playing),$(attr play4 playing)" = true,true ] || fail "play: not playing"
awk -v a="$(attr play1 t)" -v b="$(attr play4 t)" 'BEGIN {
  exit !(a - 1 > 0.3 && a - 1 < 2 && (b - 1) / (a - 1) > 2.5 && (b - 1) / (a - 1) < 6.5)
}' || fail "play: t = $(attr play1 t) at 1×, $(attr play4 t) at 4× after 1 s from 1 s"

# estc demo's page (a real 19-state run, with its truth).
"$estc" demo -o "$work/demo" >/dev/null
browse demo "paused&probe" "$work/demo/view.html"
[ "$(attr demo truth-shown)" = true ] || fail "demo: no truth ghost"
[ "$(attr demo frames)" -gt 1000 ] || fail "demo: $(attr demo frames) frames"

if [ "$failures" -gt 0 ] || [ "${VIEW_CHECK_KEEP:-}" = 1 ]; then
  echo "view-check: pages, DOMs and screenshots kept in $work" >&2
else
  rm -rf "$work"
fi
[ "$failures" = 0 ] || { echo "view-check: $failures failures" >&2; exit 1; }
echo "view-check: the replay page passes in $(chromium --version 2>/dev/null | head -1)"
