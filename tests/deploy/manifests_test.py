#!/usr/bin/env python3
"""Structural checks of the deployment files against the real server.

Every YAML document of docker/k8s/ and docker/compose.yaml parses; the ports, probes, user and
grace period the manifests depend on agree with each other and with docker/Dockerfile; every
flag in the ConfigMap's flagfile is a real posefair-server flag, and the server starts with
that flagfile. Usage: manifests_test.py SOURCE_DIR POSEFAIR_SERVER. Exit 77 (skipped) without
PyYAML.
"""
import glob
import os
import re
import subprocess
import sys
import tempfile

try:
    import yaml
except ImportError:
    print("PyYAML is not installed (python3-yaml): skipped")
    sys.exit(77)

SOURCE, SERVER = sys.argv[1], sys.argv[2]
failures = []


def check(condition, what):
    if not condition:
        failures.append(what)


def load_all(path):
    with open(path) as f:
        return [d for d in yaml.safe_load_all(f) if d is not None]


dockerfile = open(os.path.join(SOURCE, "docker", "Dockerfile")).read()
expose = int(re.search(r"^EXPOSE (\d+)", dockerfile, re.M).group(1))
user = int(re.search(r"^USER (\d+)", dockerfile, re.M).group(1))
health = re.search(r"^HEALTHCHECK .*\n?.*CMD \[(.*)\]", dockerfile, re.M).group(1)
check("posefair\", \"health" in health and f"127.0.0.1:{expose}" in health,
      f"Dockerfile HEALTHCHECK runs posefair health on the exposed port: {health}")
check(re.search(r"^STOPSIGNAL SIGTERM", dockerfile, re.M), "Dockerfile STOPSIGNAL SIGTERM")

docs = []
for path in sorted(glob.glob(os.path.join(SOURCE, "docker", "k8s", "*.yaml"))):
    docs += load_all(path)
by_kind = {}
for d in docs:
    by_kind.setdefault(d["kind"], []).append(d)
for kind in ["ConfigMap", "Secret", "Deployment", "Service", "HorizontalPodAutoscaler",
             "PodDisruptionBudget"]:
    check(kind in by_kind, f"a {kind} in docker/k8s")

deployment = by_kind["Deployment"][0]
pod = deployment["spec"]["template"]["spec"]
container = pod["containers"][0]
labels = deployment["spec"]["template"]["metadata"]["labels"]
check(deployment["spec"]["selector"]["matchLabels"] == labels, "Deployment selector = pod labels")
ports = {p["name"]: p["containerPort"] for p in container["ports"]}
check(ports.get("grpc") == expose, f"container port grpc = Dockerfile EXPOSE {expose}")
for probe in ["readinessProbe", "livenessProbe"]:
    check(container[probe].get("grpc", {}).get("port") == expose, f"{probe} is a gRPC probe on {expose}")
check(pod["securityContext"].get("runAsNonRoot") is True, "runAsNonRoot")
check(pod["securityContext"].get("runAsUser") == user, f"runAsUser = Dockerfile USER {user}")
check(container["securityContext"].get("readOnlyRootFilesystem") is True, "read-only root filesystem")
check("limits" in container["resources"] and "requests" in container["resources"],
      "resource requests and limits")

services = by_kind["Service"]
check(any(s["spec"].get("clusterIP") == "None" for s in services), "a headless Service")
check(any(s["spec"].get("type", "ClusterIP") == "ClusterIP" and s["spec"].get("clusterIP") != "None"
          for s in services), "a ClusterIP Service")
for s in services:
    check(s["spec"]["selector"] == labels, f"Service {s['metadata']['name']} selects the pods")
    for p in s["spec"]["ports"]:
        target = p["targetPort"]
        check(ports.get(target, target) == expose, f"Service {s['metadata']['name']} reaches {expose}")
hpa = by_kind["HorizontalPodAutoscaler"][0]
check(hpa["spec"]["scaleTargetRef"]["name"] == deployment["metadata"]["name"], "HPA targets the Deployment")
check(hpa["spec"]["metrics"][0]["resource"]["name"] == "cpu", "HPA on CPU")
pdb = by_kind["PodDisruptionBudget"][0]
check(pdb["spec"]["selector"]["matchLabels"] == labels, "PDB selects the pods")

# The flagfile: mounted where the args say, every flag real, the port and grace consistent.
config = by_kind["ConfigMap"][0]
flagfile = config["data"]["server.flags"]
mount = [m for m in container["volumeMounts"] if m["name"] == "flags"][0]["mountPath"]
check(f"--flagfile={mount}/server.flags" in container["args"], "args load the mounted flagfile")
flags = dict(re.findall(r"^--(\w+)=(.*)$", flagfile, re.M))
helpfull = subprocess.run([SERVER, "--helpfull"], capture_output=True, text=True).stdout
known = set(re.findall(r"^\s+--(\w+) \(", helpfull, re.M))
for name in flags:
    check(name in known, f"--{name} is a posefair-server flag")
check(flags.get("listen", "").endswith(f":{expose}"), "the flagfile listens on the exposed port")
# Metrics: the flag's port is the container's metrics port and the scrape annotation's, and
# docker/prometheus/prometheus.yml scrapes it through the headless Service.
metrics_port = int(flags.get("metrics_listen", ":0").rsplit(":", 1)[1])
annotations = deployment["spec"]["template"]["metadata"].get("annotations", {})
check(ports.get("metrics") == metrics_port and metrics_port > 0,
      f"container port metrics = --metrics_listen's port {metrics_port}")
check(annotations.get("prometheus.io/scrape") == "true" and
      annotations.get("prometheus.io/port") == str(metrics_port), "scrape annotations")
prometheus_yml = yaml.safe_load(open(os.path.join(SOURCE, "docker", "prometheus", "prometheus.yml")))
dns = prometheus_yml["scrape_configs"][0]["dns_sd_configs"][0]
headless = [s for s in services if s["spec"].get("clusterIP") == "None"][0]["metadata"]["name"]
check(dns["port"] == metrics_port and dns["names"][0].startswith(headless + "."),
      f"prometheus.yml scrapes {headless} on {metrics_port}: {dns}")
# Files the flags name are in the mounted Secret.
secret = by_kind["Secret"][0]
secret_mount = [m for m in container["volumeMounts"] if m["name"] == "secrets"][0]["mountPath"]
check([v for v in pod["volumes"] if v["name"] == "secrets"][0]["secret"]["secretName"]
      == secret["metadata"]["name"], "the secrets volume is the Secret")
for name in ["auth_token_file", "tls_cert", "tls_key", "tls_client_ca"]:
    if name in flags:
        path = flags[name]
        check(path.startswith(secret_mount + "/") and
              path[len(secret_mount) + 1:] in secret.get("stringData", secret.get("data", {})),
              f"--{name}={path} is a key of the mounted Secret")
check("auth_token_file" in flags or "tls_cert" in flags,
      "beyond loopback the server runs with a token or TLS (not --insecure)")
check("insecure" not in flags, "the cluster flags do not pass --insecure")
grace = float(flags.get("grace_seconds", "10"))
check(pod["terminationGracePeriodSeconds"] > grace,
      f"terminationGracePeriodSeconds > --grace_seconds ({grace})")

# The real server takes the flagfile as the pod has it (0.0.0.0, so the token is what lets it
# listen), with the Secret's files written where the flags expect them.
with tempfile.TemporaryDirectory() as tmp:
    text = flagfile.replace(":50051", ":0").replace(f":{metrics_port}", ":0").replace(secret_mount, tmp)
    for key, value in secret.get("stringData", {}).items():
        with open(os.path.join(tmp, key), "w") as out:
            out.write(value)
    with open(os.path.join(tmp, "server.flags"), "w") as out:
        out.write(text)
    proc = subprocess.Popen([SERVER, f"--flagfile={tmp}/server.flags"], stderr=subprocess.PIPE,
                            text=True)
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if "listening on" in line or len(lines) > 5:
            break
    proc.terminate()
    proc.wait(timeout=30)
log = "".join(lines)
check("listening on 0.0.0.0:0" in log and "2 worker threads" in log and
      "token authentication on" in log, f"posefair-server starts with the flagfile: {log.strip()}")
check(proc.returncode == 0, f"and stops cleanly on SIGTERM (exit {proc.returncode})")

compose = load_all(os.path.join(SOURCE, "docker", "compose.yaml"))[0]
server = compose["services"]["posefair"]
check(server["build"]["dockerfile"] == "docker/Dockerfile", "compose builds docker/Dockerfile")
check(any(str(p).endswith(f":{expose}") for p in server["ports"]), "compose publishes the port")
check("health" in server["healthcheck"]["test"], "compose health check runs posefair health")
once = compose["services"]["smooth-once"]
check(once["depends_on"]["posefair"]["condition"] == "service_healthy", "the client waits for health")
check(f"posefair:{expose}" in once["command"], "the client smooths against the server")

for f in failures:
    print("FAILED:", f)
print(f"{len(docs)} Kubernetes documents and compose checked, {len(failures)} failures")
sys.exit(1 if failures else 0)
