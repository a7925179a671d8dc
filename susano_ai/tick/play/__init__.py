"""The game layer (docs/play.md): world + game state -> a role for each robot -> a skill for
each role -> a goal pose with kick, chip and dribbler intents. Pure and deterministic; the rules
layer makes its goals legal."""

from .plays import GameLayer

__all__ = ["GameLayer"]
