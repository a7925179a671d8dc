"""The paper's motion planner: DPL obstacle avoidance, speed ramp and turning cap.

``plan`` (in ``planner.py``) is the entry point; docs/planner.md describes every rule.
"""
