"""The paper's motion planner: DPL obstacle avoidance, speed ramp and turning cap."""
