"""The radio: the robot command payload, XBee API framing and the links behind one interface."""
