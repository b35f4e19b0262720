# One fault hypothesis of a diagnosis.

string fault_id           # fault id from the k11_core fault catalogue, e.g. "motor_friction:BL", "parasitic_load"
float64 magnitude         # identified magnitude in the catalogue unit of that fault mode; NaN = not identified
float64 magnitude_std     # 1-sigma uncertainty of magnitude, same unit; NaN = unknown
float64 weight            # relative belief in this candidate, in [0, 1]; weights of a Diagnosis sum to 1 when non-empty
