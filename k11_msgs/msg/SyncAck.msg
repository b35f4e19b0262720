# A participant's answer to SyncBlock k (on /k11/sync/ack): "I have handled
# every message of block k and published every output it caused". Outputs
# produced while handling block k take effect at the start of block k+1 (at
# simulated time end(k)), for every consumer alike.

std_msgs/Header header        # stamp = end of the block acknowledged (SyncBlock.header.stamp)
string participant            # the name the simulator's sync_participants lists
uint32 index                  # k
string[] topics               # the topics this participant publishes on ...
uint64[] published_counts     # ... and how many messages it has published on each since the start
string[] input_topics         # the topics it subscribes to (checked for matching at block 0)
