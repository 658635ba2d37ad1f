#!/usr/bin/env python3
"""The farm's Indexed Job (docker/k8s/posefair-batch-job.yaml), checked and run locally.

The manifest's structure: an Indexed Job whose `completions` is the N of --share, retries per
index, a usage error failing its index, the completion index reaching the command, the volume,
the Secret and the headless Service of docker/k8s/posefair.yaml. Then the Job's exact command
for each of its three indices, at once as the Job runs them, against three posefair-server
processes standing for the replicas (the manifest's target, paths and index substituted, the
Secret's token file required by the servers): every input is smoothed exactly once, every
output and report is written, and the servers took one call per input. Usage: batch_job_test.py SOURCE_DIR
POSEFAIR_SERVER POSEFAIR_CLI. Exit 77 (skipped) without PyYAML.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

try:
    import yaml
except ImportError:
    print("PyYAML is not installed (python3-yaml): skipped")
    sys.exit(77)

SOURCE, SERVER, CLI = sys.argv[1:4]
failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


def load(name):
    with open(os.path.join(SOURCE, "docker", "k8s", name)) as f:
        return [d for d in yaml.safe_load_all(f) if d]


batch = {d["kind"]: d for d in load("posefair-batch-job.yaml")}
service = {(d["kind"], d["metadata"]["name"]): d for d in load("posefair.yaml")}
job = batch["Job"]
spec = job["spec"]
pod = spec["template"]["spec"]
container = pod["containers"][0]
args = container["args"]
share = args[args.index("--share") + 1]
check(spec["completionMode"] == "Indexed", "an Indexed Job")
check(share == f"$(SHARE_INDEX)/{spec['completions']}",
      f"--share {share} takes the completion index of `completions` ({spec['completions']})")
env = {e["name"]: e for e in container["env"]}
check(env["SHARE_INDEX"]["valueFrom"]["fieldRef"]["fieldPath"] ==
      "metadata.annotations['batch.kubernetes.io/job-completion-index']",
      "SHARE_INDEX is the pod's completion index")
check(spec.get("backoffLimitPerIndex", 0) >= 1 and pod["restartPolicy"] == "Never",
      "each index is retried on its own (backoffLimitPerIndex, restartPolicy Never)")
rule = [r for r in spec["podFailurePolicy"]["rules"] if r["action"] == "FailIndex"][0]
check(rule["onExitCodes"]["containerName"] == container["name"] and
      rule["onExitCodes"]["values"] == [2], "a usage error (exit 2) fails its index at once")
mounts = {m["name"]: m["mountPath"] for m in container["volumeMounts"]}
volumes = {v["name"]: v for v in pod["volumes"]}
check(volumes["data"]["persistentVolumeClaim"]["claimName"] ==
      batch["PersistentVolumeClaim"]["metadata"]["name"], "the data volume is the file's claim")
check("ReadWriteMany" in batch["PersistentVolumeClaim"]["spec"]["accessModes"],
      "every pod may write the shared volume")
check(volumes["secrets"]["secret"]["secretName"] in
      {name for kind, name in service if kind == "Secret"}, "the Secret of posefair.yaml")
token_file = args[args.index("--auth-token-file") + 1]
check(token_file.startswith(mounts["secrets"] + "/"), "the token file is in the mounted Secret")
target = args[args.index("--server") + 1]
headless = service[("Service", "posefair-headless")]
check(headless["spec"]["clusterIP"] == "None" and
      target == f"dns:///{headless['metadata']['name']}:{headless['spec']['ports'][0]['port']}",
      f"--server {target} is the headless Service (round robin over the replicas)")
dockerfile = open(os.path.join(SOURCE, "docker", "Dockerfile")).read()
check(pod["securityContext"]["runAsUser"] == int(re.search(r"^USER (\d+)", dockerfile, re.M).group(1)),
      "runs as the image's user")


def start_server(token_path):
    process = subprocess.Popen([SERVER, "--listen", "127.0.0.1:0", "--auth_token_file",
                                token_path, "--grace_seconds", "1"], stderr=subprocess.PIPE,
                               text=True)
    for line in process.stderr:
        match = re.search(r"\(port (\d+)\)", line)
        if match:
            return process, int(match.group(1))
    raise RuntimeError("posefair-server did not start")


work = tempfile.mkdtemp(prefix="posefair-job-")
try:
    data, secrets = os.path.join(work, "data"), os.path.join(work, "secrets")
    os.makedirs(os.path.join(data, "captures", "day2"))
    os.makedirs(secrets)
    secret = service[("Secret", "posefair-secrets")]
    with open(os.path.join(secrets, os.path.basename(token_file)), "w") as f:
        f.write(secret["stringData"]["tokens"])
    tum = open(os.path.join(SOURCE, "data", "freiburg1_xyz-groundtruth.txt")).read().splitlines(True)
    names = []
    for i in range(7):
        name = f"captures/{'day2/' if i % 2 else ''}take{i}.txt"
        with open(os.path.join(data, name), "w") as f:
            f.writelines(tum[:300 + 200 * i])
        names.append(name)
    shutil.copy(os.path.join(SOURCE, "data", "cmu_131_01_walk_2s.bvh"),
                os.path.join(data, "captures", "walk.bvh"))
    names.append("captures/walk.bvh")
    list_path = args[args.index("--input-list") + 1]
    with open(list_path.replace(mounts["data"], data), "w") as f:
        f.write("# the batch\n" + "\n".join(names) + "\n")

    servers = [start_server(os.path.join(secrets, os.path.basename(token_file))) for _ in range(3)]
    local_target = "ipv4:" + ",".join(f"127.0.0.1:{port}" for _, port in servers)
    runs = []
    for index in range(spec["completions"]):
        command = [CLI] + [a.replace("$(SHARE_INDEX)", str(index)).replace(target, local_target)
                           .replace(mounts["data"], data).replace(mounts["secrets"], secrets)
                           for a in args]
        check(container["command"] == ["posefair"], "the image's CLI")
        runs.append(subprocess.Popen(command, cwd=container["workingDir"].replace(mounts["data"], data),
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True))
    smoothed = []
    for index, run in enumerate(runs):
        err = run.communicate(timeout=300)[1]
        check(run.returncode == 0, f"index {index} exits 0: {err[-500:]}")
        table = err[err.index("file "):] if "file " in err else ""
        smoothed += re.findall(r"^(\S+) +\d+ +[0-9.]+  ok$", table, re.M)
    check(sorted(smoothed) == sorted(os.path.basename(n) for n in names),
          f"every input smoothed exactly once over the indices: {sorted(smoothed)}")
    out = args[args.index("-o") + 1].replace(mounts["data"], data)
    reports = args[args.index("--report") + 1].replace(mounts["data"], data)
    for n in names:
        base = os.path.basename(n)
        check(os.path.getsize(os.path.join(out, base)) > 0, f"{base} written")
        check(os.path.exists(os.path.join(reports, base + ".json")), f"{base}'s report written")
    calls = []
    for process, port in servers:
        process.terminate()
        calls.append(len(re.findall(r"Smooth tracks=", process.communicate(timeout=30)[1])))
    # One call per input, over the replicas: round robin picks among those whose connection
    # is up, so how a pod's first calls spread depends on which connects first (the spread
    # itself is LoadBalancingTest's).
    check(sum(calls) == len(names), f"one call per input, over the three servers: {calls}")
finally:
    shutil.rmtree(work)

if failures:
    print(f"{len(failures)} checks failed")
    sys.exit(1)
print("all checks passed")
