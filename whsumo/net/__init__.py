"""Layer 2, the SUMO files: plain XML, netconvert, stations, sectors, vTypes, routes, .sumocfg."""
