#!/usr/bin/env bash
# dfm set-eval CKPT --set eval.KEY=VALUE [--out NEW] (train/cmd_set_eval.c):
#  - the new checkpoint differs from the old one only in its stored config: `dfm inspect` of the
#    two agrees on every line but the config's, whose only change is the key set;
#  - dfm eval of the new checkpoint uses it: the same map as the old one with --fmap-k;
#  - without --out the checkpoint is replaced in place, and the result is the same file;
#  - keys outside eval, bad values, a missing file and a corrupt checkpoint are refused with a
#    message and a non-zero exit, and the checkpoint is left as it was.
set -euo pipefail
. "$(dirname "$0")/common.sh"
test_workdir set_eval
tiny_demo wks "n_descr: 16"
tiny_trained 4 5

"$DFM" set-eval "$CK" --set eval.fmap_k=20 --out k20.safetensors > se.log 2>&1 || { cat se.log; fail "set-eval"; }
"$DFM" inspect "$CK" > old.txt
"$DFM" inspect k20.safetensors > new.txt
diff <(grep -v '^  ' old.txt) <(grep -v '^  ' new.txt) || fail "set-eval changed more than the config"
changes=$(diff <(grep '^  ' old.txt) <(grep '^  ' new.txt) | grep '^[<>]' || true)
[ "$changes" = ">     fmap_k: 20" ] || { echo "$changes"; fail "the config changed in other ways than eval.fmap_k: 20"; }

"$DFM" eval "$CK" --pairs one.txt --fmap-k 20 --out e_old > e_old.log 2>&1 || { cat e_old.log; fail "eval --fmap-k 20"; }
"$DFM" eval k20.safetensors --pairs one.txt --out e_new > e_new.log 2>&1 || { cat e_new.log; fail "eval of the new file"; }
cmp -s "e_old/${a}__${b}.map" "e_new/${a}__${b}.map" || fail "the checkpoint with eval.fmap_k = 20 is not used at k = 20"

cp "$CK" inplace.safetensors
"$DFM" set-eval inplace.safetensors --set eval.fmap_k=20 > ip.log 2>&1 || { cat ip.log; fail "set-eval in place"; }
cmp -s inplace.safetensors k20.safetensors || fail "in place and --out give different files"

# Refusals; the checkpoint stays as it was.
cp "$CK" keep.safetensors
printf 'not a checkpoint' > junk.safetensors
set +e
"$DFM" set-eval keep.safetensors --set model.width=8 > r1.log 2>&1; r1=$?
"$DFM" set-eval keep.safetensors --set eval.fmap_k=30 > r2.log 2>&1; r2=$?
"$DFM" set-eval keep.safetensors --set eval.pointmap=nearest > r3.log 2>&1; r3=$?
"$DFM" set-eval keep.safetensors > r4.log 2>&1; r4=$?
"$DFM" set-eval missing.safetensors --set eval.fmap_k=20 > r5.log 2>&1; r5=$?
"$DFM" set-eval junk.safetensors --set eval.fmap_k=20 > r6.log 2>&1; r6=$?
"$DFM" set-eval keep.safetensors --set eval.nokey=1 > r7.log 2>&1; r7=$?
set -e
[ $r1 = 2 ] && grep -q "only eval" r1.log || { cat r1.log; fail "model.width not refused (rc $r1)"; }
[ $r2 = 2 ] && grep -q "eval.fmap_k = 30" r2.log || { cat r2.log; fail "eval.fmap_k = 30 not refused (rc $r2)"; }
[ $r3 = 2 ] && grep -q "pointmap" r3.log || { cat r3.log; fail "eval.pointmap = nearest not refused (rc $r3)"; }
[ $r4 = 2 ] && grep -q -- "--set" r4.log || { cat r4.log; fail "no --set not refused (rc $r4)"; }
[ $r5 = 1 ] && grep -q "missing.safetensors" r5.log || { cat r5.log; fail "a missing file not refused (rc $r5)"; }
[ $r6 = 1 ] && grep -q "junk.safetensors" r6.log || { cat r6.log; fail "a corrupt file not refused (rc $r6)"; }
[ $r7 = 2 ] && grep -q "nokey" r7.log || { cat r7.log; fail "an unknown key not refused (rc $r7)"; }
cmp -s keep.safetensors "$CK" || fail "a refused set-eval changed the checkpoint"
ls | grep -q 'tmp\.' && fail "a temporary file was left behind"
echo "test_set_eval: all checks passed"
