#!/bin/bash
# Issue 12's other targets, each as a user runs it: hairc --version, the 3,000-hair preview
# (process and warm frames), 150,000 hairs, the 50,000-hair render, bench/render.py and
# bench/compile.py. Run from the repository: bench/targets.sh
cd "$(dirname "$0")/.."

unset PYTHONDONTWRITEBYTECODE
B=.venv/bin
echo "== uptime"; uptime
echo "== version"; for i in 1 2 3; do /usr/bin/time -f "%e s" $B/hairc --version; done
echo "== preview process"; for i in 1 2 3; do /usr/bin/time -f "%e s %M KB" $B/hairc render stdlib:default --hairs 3000 --set "render.size=(512, 512)" -o /tmp/pv.png; done
echo "== preview warm in process"; $B/python - <<'PY'
import time
from hairc.compiler.pipeline import compile_target
from hairc.runtime import pipeline
st = compile_target("stdlib:default", settings=["hairs=3000", "render.size=(512, 512)"]).style
for i in range(5):
    t=time.perf_counter(); g = pipeline.grow(st); t1=time.perf_counter(); img = pipeline.render_groom(g); t2=time.perf_counter()
    print(f"frame {t2-t:.3f} s (grow {t1-t:.3f}, render {t2-t1:.3f})", {k: round(v,3) for k,v in g.timings.items()})
PY
echo "== 150k"; rm -f /tmp/big.hair; for i in 1 2; do /usr/bin/time -f "%e s %M KB" $B/hairc build stdlib:default --hairs 150000 -o /tmp/big.hair; rm -f /tmp/big.hair; done
echo "== render 50k process"; for i in 1 2; do /usr/bin/time -f "%e s %M KB" $B/hairc render stdlib:default --hairs 50000 -o /tmp/r50.png; done
echo "== bench/render"; $B/python bench/render.py --no-compile --repeat 2 | tail -4
echo "== bench/compile"; $B/python bench/compile.py 2>&1 | tail -15
echo "== uptime"; uptime
