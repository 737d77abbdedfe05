_target_: nuplan.planning.scenario_builder.scenario_filter.ScenarioFilter
scenario_types:
  - starting_left_turn
scenario_tokens: ['026c317cfdcf519a', '028bc03bf8a258fa'
