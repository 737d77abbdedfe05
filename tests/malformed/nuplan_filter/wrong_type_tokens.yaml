_target_: nuplan.planning.scenario_builder.scenario_filter.ScenarioFilter
scenario_tokens: 5
remove_invalid_goals: true
