# How full one classification track is: from the yard's track circuits or its operators.
# The node takes it as the track's fill from its stamp on (topic track_occupancy, RELIABLE,
# TRANSIENT_LOCAL: a restarted node gets the last report of every track again).

std_msgs/Header header    # stamp = time the occupancy was valid
string track              # the classification track, as named in the yard file
float64 free_length       # [m from the track's clearance point to the last standing wagon], >= 0
uint16 wagons_standing    # wagons standing on the track [-]
# Authentication (EN 50159 category 3; README "Security"): code over every other field
uint32 sequence                     # increasing per source_id, so repetition, resequencing and deletion are detectable [-]
string source_id                    # identifier of the sending source, as named in the receiver's key file [-]
string key_id                       # identifier of the source's key that made auth_code (two may be valid during a rotation) [-]
uint8[] auth_code                   # Ed25519 signature (64 bytes) over the canonical encoding of every other field [-]; empty = unauthenticated
