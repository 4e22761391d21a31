#!/usr/bin/env bash
# CI: check docs/cluster/k8s_sweep_job.yaml without a cluster.
#
#   bash .ci/k8s.sh [FILE.yaml]        # default docs/cluster/k8s_sweep_job.yaml
#
# 1. Schema: kubernetes-validate (PyPI; it ships the Kubernetes JSON schemas, so it works offline)
#    in strict mode (unknown fields are errors) against Kubernetes 1.29 — the oldest version with
#    backoffLimitPerIndex, which the file uses — and against the newest version it ships.
# 2. Consistency, which no schema sees: both documents are batch/v1 Jobs; the shard Job is
#    Indexed with restartPolicy Never; the shard count N in `completions`, in `--shard …/N`, in the
#    merge's file pattern runs.shard-*-of-N.csv and in the wait loop's `-ge N` agree; parallelism
#    ≤ completions; `--threads` equals the CPU request; every volumeMount names a volume of its
#    pod; both Jobs mount the same results claim at the folder the shards write and the merge reads.
#
# The tool is installed into a virtual environment under target/ (reused when present; set
# K8S_VENV to put it elsewhere). Exit code 0 when every check passes, 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
FILE=${1:-docs/cluster/k8s_sweep_job.yaml}
VENV=${K8S_VENV:-target/k8s-venv}
KV_VERSION=1.37.0   # kubernetes-validate release; it ships schemas for Kubernetes 1.25 … 1.37
K8S_VERSIONS="1.29.0 1.37.0"
t0=$SECONDS

if ! "$VENV/bin/python" -c "import kubernetes_validate, yaml" 2>/dev/null \
  || [ "$("$VENV/bin/python" -c 'import kubernetes_validate.version as v; print(v.__version__)' 2>/dev/null)" != "$KV_VERSION" ]; then
  echo "k8s.sh: installing kubernetes-validate $KV_VERSION into $VENV"
  rm -rf "$VENV"
  if ! python3 -m venv "$VENV" 2>/dev/null; then
    # Debian's python3 needs python3-venv for `-m venv`.
    rm -rf "$VENV"
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv >/dev/null
    python3 -m venv "$VENV"
  fi
  "$VENV/bin/pip" install -q --disable-pip-version-check "kubernetes-validate==$KV_VERSION"
fi

echo "== schema (kubernetes-validate $KV_VERSION, strict)"
for k in $K8S_VERSIONS; do
  "$VENV/bin/kubernetes-validate" --strict -k "$k" "$FILE"
done

echo "== consistency"
"$VENV/bin/python" - "$FILE" <<'EOF'
import re
import sys

import yaml

path = sys.argv[1]
errors = []


def err(msg):
    errors.append(f"{path}: {msg}")


def get(d, *keys):
    for k in keys:
        if not isinstance(d, dict) or k not in d:
            return None
        d = d[k]
    return d


def command(c):
    return " ".join(str(x) for x in (c.get("command") or []) + (c.get("args") or []))


def check_mounts(job, pod):
    vols = {v.get("name"): v for v in pod.get("volumes") or []}
    for c in (pod.get("initContainers") or []) + (pod.get("containers") or []):
        for m in c.get("volumeMounts") or []:
            if m.get("name") not in vols:
                err(f"job {job}: container {c.get('name')} mounts volume {m.get('name')!r}, "
                    f"which is not among the pod's volumes {sorted(vols)}")
    return vols


def mount_of(c, path_prefix):
    """The volumeMount of container c whose mountPath is a prefix of path_prefix."""
    for m in c.get("volumeMounts") or []:
        mp = m.get("mountPath", "").rstrip("/")
        if path_prefix == mp or path_prefix.startswith(mp + "/"):
            return m
    return None


with open(path) as f:
    docs = [d for d in yaml.safe_load_all(f) if d is not None]
if len(docs) != 2:
    err(f"expected 2 documents (the shard Job and the merge Job), found {len(docs)}")
    docs += [{}] * (2 - len(docs))
shard_job, merge_job = docs[0], docs[1]
for d in (shard_job, merge_job):
    name = get(d, "metadata", "name")
    if d.get("apiVersion") != "batch/v1" or d.get("kind") != "Job":
        err(f"document {name!r}: expected apiVersion batch/v1, kind Job; "
            f"found {d.get('apiVersion')!r}, {d.get('kind')!r}")

# --- the shard Job ---
spec = shard_job.get("spec") or {}
pod = get(spec, "template", "spec") or {}
n = spec.get("completions")
if spec.get("completionMode") != "Indexed":
    err(f"shard job: completionMode is {spec.get('completionMode')!r}, expected 'Indexed' "
        "(JOB_COMPLETION_INDEX is the shard)")
if not isinstance(n, int) or n < 1:
    err(f"shard job: completions is {n!r}, expected the shard count (an integer >= 1)")
    n = None
par = spec.get("parallelism")
if n is not None and (not isinstance(par, int) or not 1 <= par <= n):
    err(f"shard job: parallelism is {par!r}, expected an integer in 1..completions ({n})")
if "backoffLimitPerIndex" in spec and pod.get("restartPolicy") != "Never":
    err("shard job: backoffLimitPerIndex needs restartPolicy: Never, "
        f"found {pod.get('restartPolicy')!r}")
shard_vols = check_mounts("wmr-sweep", pod)
shard_cs = pod.get("containers") or []
if len(shard_cs) != 1:
    err(f"shard job: expected 1 container, found {len(shard_cs)}")
results_claim = out_dir = None
for c in shard_cs[:1]:
    cmd = command(c)
    m = re.search(r'--shard\s+"?\$\{?JOB_COMPLETION_INDEX\}?/(\d+)"?', cmd)
    if not m:
        err(f"shard job: the command has no --shard \"${{JOB_COMPLETION_INDEX}}/N\": {cmd!r}")
    elif n is not None and int(m.group(1)) != n:
        err(f"shard job: --shard …/{m.group(1)} but completions is {n}")
    m = re.search(r"--threads\s+(\d+)", cmd)
    cpu = str(get(c, "resources", "requests", "cpu"))
    if m and cpu != m.group(1):
        err(f"shard job: --threads {m.group(1)} but the CPU request is {cpu!r}")
    m = re.search(r"wmr sweep\s+(\S+)\s", cmd)
    if m and not mount_of(c, m.group(1).rsplit("/", 1)[0]):
        err(f"shard job: the sweep file {m.group(1)} is on no mounted volume")
    m = re.search(r"--out\s+(\S+)", cmd)
    if not m:
        err(f"shard job: the command has no --out: {cmd!r}")
    else:
        out_dir = m.group(1).rstrip("/")
        mnt = mount_of(c, out_dir)
        if not mnt:
            err(f"shard job: --out {out_dir} is on no mounted volume")
        else:
            results_claim = get(shard_vols.get(mnt["name"]), "persistentVolumeClaim", "claimName")
            if results_claim is None:
                err(f"shard job: --out {out_dir} is on volume {mnt['name']!r}, "
                    "not on a persistentVolumeClaim the merge can share")

# --- the merge Job ---
mpod = get(merge_job, "spec", "template", "spec") or {}
merge_vols = check_mounts("wmr-sweep-merge", mpod)
cs = mpod.get("containers") or []
inits = mpod.get("initContainers") or []
merge_cmd = next((command(c) for c in cs if "sweep merge" in command(c)), None)
if merge_cmd is None:
    err("merge job: no container runs `wmr sweep merge`")
else:
    c = next(c for c in cs if "sweep merge" in command(c))
    files = re.findall(r"(\S*)runs\.shard-\*-of-(\d+)\.csv", merge_cmd)
    if len(files) != 1:
        err(f"merge job: expected one file pattern …runs.shard-*-of-N.csv, found {merge_cmd!r}")
    else:
        folder, k = files[0][0].rstrip("/"), int(files[0][1])
        if n is not None and k != n:
            err(f"merge job: merges runs.shard-*-of-{k}.csv but the shard job has {n} completions")
        if out_dir is not None and folder != out_dir:
            err(f"merge job: reads shards from {folder}/ but the shards write to {out_dir}/")
        mnt = mount_of(c, folder)
        claim = get(merge_vols.get(mnt["name"]) if mnt else None, "persistentVolumeClaim", "claimName")
        if results_claim is not None and claim != results_claim:
            err(f"merge job: {folder} is on claim {claim!r}, the shards write to claim {results_claim!r}")
if not inits:
    err("merge job: no initContainer waits for the shard files")
for c in inits:
    cmd = command(c)
    pat = re.findall(r"runs\.shard-\*-of-(\d+)\.csv", cmd)
    ge = re.findall(r"-ge\s+(\d+)", cmd)
    if n is not None and (pat != [str(n)] or ge != [str(n)]):
        err(f"init container {c.get('name')}: waits for runs.shard-*-of-{pat} and -ge {ge}, "
            f"expected {n} and {n}: {cmd!r}")

if errors:
    print("\n".join(errors), file=sys.stderr)
    sys.exit(1)
print(f"{path}: 2 Jobs consistent: {n} shards (completions, --shard, merge pattern, wait loop), "
      f"parallelism {par}, --threads = CPU request, volumes present, shared claim {results_claim!r}")
EOF
echo "k8s.sh: OK: $FILE valid (strict) against Kubernetes ${K8S_VERSIONS// /, } and consistent ($((SECONDS - t0)) s)"
