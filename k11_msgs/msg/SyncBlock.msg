# Reproducible sync point of the graph (published by the simulator on
# /k11/sync/block, LATCHED QoS). Simulated time advances in blocks; block k
# holds every sample with stamp in [end(k-1), end(k)). After publishing all of
# block k's messages the simulator publishes this message and waits until every
# participant it names has answered with a SyncAck for block k; only then does
# it simulate block k+1. Block 0 is empty (end 0): its acks mean "ready".
#
# Completeness: topics[i] / published_counts[i] give, for every topic the sync
# members (the simulator's process and every participant) publish on, how many
# messages they have published on it since the start. A participant handles
# block k only once it has received at least that many messages on each topic
# it subscribes to, so nothing published before the sync point is handled late.

std_msgs/Header header        # stamp = end of block k (exclusive), s of simulated time
uint32 index                  # k (0 = the ready handshake before t = 0)
float64 period_s              # block length, s
string[] participants         # names whose SyncAck the simulator waits for
string[] topics
uint64[] published_counts
