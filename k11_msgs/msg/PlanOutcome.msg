# What a prognoser predicts for one candidate plan (the answer of PredictPlans),
# from the estimate of its latest prognosis: the decision maker's per-candidate objectives.

uint32 candidate_index              # index of the candidate in the request
bool valid                          # false: the candidate was refused (see message); the rest is NaN
bool completes                      # true: the predicted (mean) run finishes the plan before any EOL event
float64 predicted_energy_j          # J, battery energy the plan is predicted to use (to plan end or to the first EOL event)
float64 predicted_duration_s        # s, predicted time to complete the plan (NaN when it does not complete)
float64 predicted_health_margin_s   # s, smallest (predicted mean time of an EOL event - plan end) over the EOL constraints; +inf = none within the horizon
EolPrediction[] events              # per EOL constraint, as in Prognosis (RUL from the response's prediction_time)
string message                      # why it was refused, or notes
