# An end-of-life constraint violation that happened (ground truth).

string event      # "battery_eod" or "winding_overtemp:<wheel>"
float64 time_s    # s, simulation time of the first violation
string detail     # e.g. "cell_07 below V- (charge: SOC 0.4 %, rest voltage 3.104 V)": battery_eod says whether charge or voltage sag (SOC >= 20 %) caused it
