# A fault in force in the simulator (ground truth), for scoring.

string fault_id           # catalogue fault id
float64 magnitude         # magnitude in force now (grows for progressive faults), catalogue unit
float64 final_magnitude   # magnitude it grows towards (= magnitude when abrupt)
float64 onset_time_s      # s, simulation time of onset
uint8 progression         # 0 abrupt, 1 progressive
