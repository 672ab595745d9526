#!/bin/bash
# Run #14's reproducers on release binaries; print seconds, peak KB, exit code, stderr lines, stdout bytes.
# usage: bash .ci/hostile-measure.sh "$PWD"   (after cargo build --release --bins)
# Not part of CI: a measurement of issue #14 reproducers (time and peak memory via /usr/bin/time).
R=$1; SP=$R/target/release/stability-plot; PA=$R/target/release/particles
W=$(mktemp -d); cd $W; mkdir out; cp $R/scenes/*.toml .
python3 - <<'PY'
def tab(s, name):
    rows=[]
    for i in range(s):
        rows.append("["+",".join(("\"1/%d\""%(s-1)) if j<i else "0" for j in range(s))+"]")
    open(name,"w").write("a = [%s]\nb = [%s]\n"%(",\n".join(rows), ",".join("\"1/%d\""%s for _ in range(s))))
for s in (40,100,200,400,500): tab(s,"ssp%d.toml"%s)
open("sub.toml","w").write("a = [[0,0],[1e-320,0]]\nb = [0,1]\n")
base=open("campfire.toml").read()
def scene(name, repl):
    open(name,"w").write(base.replace(*repl) if repl else base)
scene("fps.toml", ("fps = 24","fps = 1e-300"))
scene("period.toml", ("period = 0.041666666666666664","period = 1e-9"))
scene("rate.toml", ("rate = 2.5 ","rate = 1e7 "))
scene("up.toml", ('name = "campfire"','name = "../outside"'))
scene("abs.toml", ('name = "campfire"','name = "/tmp/abs-outside"'))
scene("sub0.toml", ('dt = "frame"','substeps = 0'))
scene("w0.toml", ("width = 480","width = 0"))
scene("w1e5.toml", ("width = 480","width = 100000"))
scene("col4.toml", ("background = [0.01, 0.008, 0.012]","background = [0.01, 0.008, 0.012, 1]"))
PY
mkfifo fifo.toml
run() { local name=$1; shift; /usr/bin/time -f "%e %M" -o t.txt timeout 60 "$@" >o.txt 2>e.txt; rc=$?; printf "%-34s %6s s %8s KB rc=%-3s err=%s out=%sB | %s\n" "$name" $(cat t.txt | tail -1) $rc $(wc -l <e.txt) $(wc -c <o.txt) "$(head -c 150 e.txt | tr '\n' ' ')"; }
run alpha-subnormal $SP info --scheme modified-euler:alpha=1e-320
run tableau-subnormal $SP info --tableau sub.toml
run re-overflow $SP region --scheme rk4 --re=-1e308,1e308 --im=-1,1 -o out/x.svg
run re-only $SP region --scheme rk4 --re=-1e308,1e308 -o out/x.svg
run decay-1e9 $SP simulate --scheme rk4 --problem decay:lambda=-1e9 --frames 2
run fudge $SP simulate --scheme rk4 --problem decay --fudge 1e-300
run t-end $SP simulate --scheme rk4 --problem decay --t-end 1e12
run rotation-1e6 $SP simulate --scheme rk4 --problem rotation:omega=1e6
run spring-1e300 $SP simulate --scheme rk4 --problem spring:k=1e300
run vdp-1e6 $SP simulate --scheme rk4 --problem van-der-pol:mu=1e6 --frames 2
run stiff-decay $SP simulate --scheme rk4 --problem stiff-decay
run dt-subnormal $SP simulate --scheme rk4 --problem decay --dt 1e-320
run robertson-rk4 $SP simulate --scheme rk4 --problem robertson --dt stable
run frames-huge $PA campfire.toml --frames 4294967295 --out out
run fps-tiny $PA fps.toml --out out
run period-tiny $PA period.toml --out out
run rate-1e7 $PA rate.toml --frames 2 --out out
run stages500 $SP info --tableau ssp500.toml
run dev-zero-scene $PA /dev/zero
run dev-urandom-tab $SP info --tableau /dev/urandom
run fifo-scene $PA fifo.toml
run fifo-tab $SP info --tableau fifo.toml
run name-up $PA up.toml --out out --frames 2
run name-abs-gif $PA abs.toml --out out --frames 2 --format gif
run dump-proc $PA campfire.toml --out out --frames 6 --dump /proc/x.csv
run substeps0 $PA sub0.toml --frames 2
run width0 $PA w0.toml --frames 2
run width1e5 $PA w1e5.toml --frames 2
run color4 $PA col4.toml --frames 2
run dup-param $SP info --scheme modified-euler:alpha=0.6,alpha=0.7
run dup-problem $SP simulate --scheme rk4 --problem decay:lambda=1,lambda=2
run no-problem $SP simulate --scheme rk4
run frames-neg $SP simulate --scheme rk4 --problem decay --frames -1
for s in 40 100 200 400; do run info-ssp$s $SP info --tableau ssp$s.toml; done
run info-all-json $SP info --scheme all --json
ls -A out; ls /tmp/abs-outside* 2>/dev/null; ls -A | grep -v toml
rm -rf $W
