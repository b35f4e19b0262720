# An end-of-life constraint violation that happened (ground truth).

string event      # "battery_eod" or "winding_overtemp:<wheel>"
float64 time_s    # s, simulation time of the first violation
string detail     # e.g. "cell 07 at 2.999 V"
