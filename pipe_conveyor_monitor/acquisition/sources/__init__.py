"""Where bridge samples come from: the simulated rig, a Modbus TCP transmitter, a TDMS file."""
