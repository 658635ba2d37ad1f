# `promtool test rules` cases for docker/prometheus/posefair-rules.yml: each alert fires on
# the series that should trigger it, and not on a healthy replica.
rule_files:
  - ../../docker/prometheus/posefair-rules.yml
evaluation_interval: 1m
tests:
  # A replica failing 5% of its calls, near its call limit; another one down.
  - interval: 1m
    input_series:
      - series: 'posefair_requests_total{job="posefair",instance="a:9090",rpc="Smooth",code="OK"}'
        values: '0+95x20'
      - series: 'posefair_requests_total{job="posefair",instance="a:9090",rpc="Smooth",code="INTERNAL"}'
        values: '0+5x20'
      - series: 'posefair_calls_in_flight{job="posefair",instance="a:9090"}'
        values: '60x20'
      - series: 'posefair_max_concurrent_calls{job="posefair",instance="a:9090"}'
        values: '64x20'
      - series: 'up{job="posefair",instance="b:9090"}'
        values: '0x20'
    alert_rule_test:
      - eval_time: 10m
        alertname: PosefairHighErrorRatio
        exp_alerts:
          - exp_labels: {severity: page}
            exp_annotations:
              summary: "posefair: 5% of calls fail on the server"
              description: Look up the failing calls' request ids in the JSON logs (code INTERNAL).
      - eval_time: 10m
        alertname: PosefairSaturated
        exp_alerts:
          - exp_labels: {severity: page, job: posefair, instance: "a:9090"}
            exp_annotations:
              summary: "posefair a:9090: over 90% of --max_concurrent_rpcs in use"
              description: Add replicas (the HPA's maximum) or raise the limit if CPU allows.
      - eval_time: 10m
        alertname: PosefairReplicaDown
        exp_alerts:
          - exp_labels: {severity: page, job: posefair, instance: "b:9090"}
            exp_annotations:
              summary: "posefair b:9090 is not serving metrics"
  # A healthy replica: nothing fires.
  - interval: 1m
    input_series:
      - series: 'posefair_requests_total{job="posefair",instance="a:9090",rpc="Smooth",code="OK"}'
        values: '0+100x20'
      - series: 'posefair_requests_total{job="posefair",instance="a:9090",rpc="Smooth",code="INVALID_ARGUMENT"}'
        values: '0+30x20'
      - series: 'posefair_calls_in_flight{job="posefair",instance="a:9090"}'
        values: '10x20'
      - series: 'posefair_max_concurrent_calls{job="posefair",instance="a:9090"}'
        values: '64x20'
      - series: 'up{job="posefair",instance="a:9090"}'
        values: '1x20'
    alert_rule_test:
      - {eval_time: 10m, alertname: PosefairHighErrorRatio, exp_alerts: []}
      - {eval_time: 10m, alertname: PosefairSaturated, exp_alerts: []}
      - {eval_time: 10m, alertname: PosefairReplicaDown, exp_alerts: []}
