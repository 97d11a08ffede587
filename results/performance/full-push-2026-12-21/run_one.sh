#!/usr/bin/env bash
# run_one.sh <label> <code root> <domain>: one full Push budget run over ROS with its bag, timed.
set -eo pipefail
label=$1 root=$2 domain=$3
source /work/main/.venv/bin/activate
export AMENT_PREFIX_PATH=$VIRTUAL_ENV
set +u; source "$root/install/setup.bash"
export PYTHONPATH="$root/src/gargaml_learner:$root/src/fetch_sim_node:$root/src/gargaml_common:$PYTHONPATH"
export ROS_DOMAIN_ID=$domain ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST OMP_NUM_THREADS=1
mkdir -p /tmp/gargaml-ros-domains; exec 9>"/tmp/gargaml-ros-domains/$domain.lock"
flock -n 9 || { echo "domain $domain in use"; exit 1; }
dir=/work/bench/$label; rm -rf "$dir"; mkdir -p "$dir"; cd "$dir"
git -C "$root" rev-parse HEAD > commit.txt
/usr/bin/time -v -o time.txt python -m gargaml_learner.cli train --algo sac_her --task FetchPush --preset budget \
  --seed 1 --run-dir runs/push --sim-namespace /ba_$label --no-progress > train.log 2>&1
echo "rc $?" >> time.txt
