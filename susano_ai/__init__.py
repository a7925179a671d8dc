"""susano-ai: a real-time team AI for the RoboCup Small Size League.

After the MCT Susano Logics 2019 team description paper: DPL obstacle avoidance and a speed ramp
planned every 16 ms, radio frames to an XBee, every tick recorded to MCAP.
"""

__version__ = "0.1.0"
