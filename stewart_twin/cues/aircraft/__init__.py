"""JSBSim-flown upsets: the headless, socket-free flight model, the scripted upset entry and
FAA recovery pilot, and the FAA upset / recovery numbers of a flight."""
