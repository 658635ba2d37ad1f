# Recording and alert rules for posefair-server's metrics (docs/operations.md, "Metrics").
# Checked by `promtool check rules` and unit-tested by `promtool test rules` in the suite
# (tests/deploy/posefair-rules.test.yml). Thresholds are starting points: tune them to the
# traffic you see.
groups:
  - name: posefair.recording
    rules:
      # Calls per second by RPC and status code.
      - record: posefair:requests:rate5m
        expr: sum by (rpc, code) (rate(posefair_requests_total[5m]))
      # The share of calls that failed on the server's side: INTERNAL, UNKNOWN, DATA_LOSS or
      # UNIMPLEMENTED (a client's bad input, deadline or cancellation is not the service's
      # error; refusals are saturation, alerted below).
      - record: posefair:error_ratio:rate5m
        expr: |
          sum(rate(posefair_requests_total{code=~"INTERNAL|UNKNOWN|DATA_LOSS|UNIMPLEMENTED"}[5m]))
            / clamp_min(sum(rate(posefair_requests_total[5m])), 1e-9)
      # p99 call duration by RPC.
      - record: posefair:request_duration_seconds:p99_5m
        expr: |
          histogram_quantile(0.99,
            sum by (rpc, le) (rate(posefair_request_duration_seconds_bucket[5m])))
      # p99 per-track stream lag.
      - record: posefair:stream_lag_seconds:p99_5m
        expr: histogram_quantile(0.99, sum by (le) (rate(posefair_stream_lag_seconds_bucket[5m])))
      # The share of the batch-call limit in use, per replica.
      - record: posefair:calls_in_flight:ratio
        expr: posefair_calls_in_flight / posefair_max_concurrent_calls

  - name: posefair.alerts
    rules:
      - alert: PosefairHighErrorRatio
        expr: posefair:error_ratio:rate5m > 0.01
        for: 5m
        labels: {severity: page}
        annotations:
          summary: "posefair: {{ $value | humanizePercentage }} of calls fail on the server"
          description: Look up the failing calls' request ids in the JSON logs (code INTERNAL).
      - alert: PosefairSlowCalls
        expr: posefair:request_duration_seconds:p99_5m{rpc="Smooth"} > 5
        for: 10m
        labels: {severity: ticket}
        annotations:
          summary: "posefair: p99 Smooth latency {{ $value | humanizeDuration }}"
      - alert: PosefairSaturated
        expr: posefair:calls_in_flight:ratio > 0.9
        for: 5m
        labels: {severity: page}
        annotations:
          summary: "posefair {{ $labels.instance }}: over 90% of --max_concurrent_rpcs in use"
          description: Add replicas (the HPA's maximum) or raise the limit if CPU allows.
      - alert: PosefairRefusingCalls
        expr: sum by (limit) (rate(posefair_refusals_total{limit=~"max_concurrent_rpcs|max_calls_per_peer|max_streams"}[5m])) > 0
        for: 5m
        labels: {severity: ticket}
        annotations:
          summary: "posefair refuses calls at {{ $labels.limit }}"
      - alert: PosefairQueueGrowing
        expr: posefair_queued_jobs > 16
        for: 5m
        labels: {severity: ticket}
        annotations:
          summary: "posefair {{ $labels.instance }}: {{ $value }} solves wait for a call thread"
      - alert: PosefairStreamsNearLimit
        expr: posefair_active_streams / posefair_max_streams > 0.8
        for: 5m
        labels: {severity: ticket}
        annotations:
          summary: "posefair {{ $labels.instance }}: streams at {{ $value | humanizePercentage }} of --max_streams"
      - alert: PosefairStreamLagHigh
        expr: posefair:stream_lag_seconds:p99_5m > 1
        for: 5m
        labels: {severity: ticket}
        annotations:
          summary: "posefair: p99 stream lag {{ $value | humanizeDuration }}"
      - alert: PosefairReplicaDown
        expr: up{job="posefair"} == 0
        for: 2m
        labels: {severity: page}
        annotations:
          summary: "posefair {{ $labels.instance }} is not serving metrics"
      - alert: PosefairStuckDraining
        expr: posefair_draining == 1
        for: 2m
        labels: {severity: ticket}
        annotations:
          summary: "posefair {{ $labels.instance }} has been draining for over 2 minutes"
      - alert: PosefairAuthenticationFailures
        expr: rate(posefair_authentication_failures_total[5m]) > 1
        for: 10m
        labels: {severity: ticket}
        annotations:
          summary: "posefair: {{ $value }} unauthenticated calls per second (a stale token?)"
