"""k11_gs: the K11 ground station (issue 28): a node serving a web page of the graph's
telemetry and reasoning, with fault injection, pause and deadman manual drive."""
