"""uvms_scenario: scenario files, schema, typed Scenario, task definitions and run assembly."""
