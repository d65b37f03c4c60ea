"""Files in and out: YAML/JSON loading, schema validation, maps, policies, robots, scenarios and
atomic output writing."""
