# A speed measured for a cut by a track-side detector (radar, wheel sensors).

std_msgs/Header header    # stamp = measurement time
string cut_id             # identifier of the measured cut
string detector_id        # identifier of the detector
float64 chainage          # detector position [m from the release point]
float64 speed             # measured speed [m/s]
# Authentication (EN 50159 category 3; README "Security"): code over every other field
uint32 sequence                     # increasing per source_id, so repetition, resequencing and deletion are detectable [-]
string source_id                    # identifier of the sending source, as named in the receiver's key file [-]
string key_id                       # identifier of the source's key that made auth_code (two may be valid during a rotation) [-]
uint8[] auth_code                   # Ed25519 signature (64 bytes) over the canonical encoding of every other field [-]; empty = unauthenticated
