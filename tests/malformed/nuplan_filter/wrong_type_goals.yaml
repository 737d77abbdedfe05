scenario_tokens:
  - '026c317cfdcf519a'
remove_invalid_goals: sometimes
