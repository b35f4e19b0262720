# Prediction for one end-of-life constraint (paper eqs. 41-45).

string event                 # "battery_eod" (any cell below 3.0 V) or "winding_overtemp:FL" ... ":BR" (winding above 70 degC)
float64 time_of_event_s      # s, predicted absolute time (same clock as header stamps) of the event, mean; +inf = not within horizon
float64 rul_mean_s           # s, remaining useful life from prediction_time, mean; +inf = not within horizon
float64 rul_std_s            # s, standard deviation of the RUL
float64[] percentiles        # e.g. [5, 50, 95]
float64[] rul_percentiles_s  # s, RUL at those percentiles
float64 probability_within_horizon  # probability the event happens before the prediction horizon, in [0, 1]
