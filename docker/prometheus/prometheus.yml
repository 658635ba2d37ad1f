# A Prometheus configuration for posefair on Kubernetes: every pod behind the headless
# Service (docker/k8s/posefair.yaml) is scraped on its metrics port, found by DNS (one A record
# per ready pod). With a Prometheus built with Kubernetes discovery, the pods' prometheus.io/*
# annotations serve the same purpose (docs/operations.md). Checked by `promtool check config`
# in the suite.
global:
  scrape_interval: 15s
  evaluation_interval: 15s
rule_files:
  - posefair-rules.yml
scrape_configs:
  - job_name: posefair
    dns_sd_configs:
      - names: [posefair-headless.default.svc.cluster.local]
        type: A
        port: 9090
        refresh_interval: 30s
