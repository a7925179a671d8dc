"""SSL-Vision: decoding, the multicast receiver, the embedded vision source."""
