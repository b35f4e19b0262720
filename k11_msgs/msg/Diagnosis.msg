# The output of a diagnoser (DX), on /k11/diagnosis. Several diagnosers may
# publish side by side; `diagnoser` tells them apart.

uint8 STATUS_NOMINAL=0      # no fault detected; candidates empty
uint8 STATUS_DETECTED=1     # a deviation was detected; candidates = the consistent set
uint8 STATUS_ISOLATED=2     # a single fault mode (or an ambiguity group that will not shrink) remains
uint8 STATUS_IDENTIFIED=3   # isolated, and the magnitude is estimated

std_msgs/Header header               # stamp = time of the data this diagnosis explains
string diagnoser                     # e.g. "qed", "hyde_like", "third_party_x"
uint8 status
builtin_interfaces/Time detection_time   # when the fault was detected; zero while nominal
builtin_interfaces/Time isolation_time   # last change of the candidate set to an isolated one; zero until isolated
FaultCandidate[] candidates
