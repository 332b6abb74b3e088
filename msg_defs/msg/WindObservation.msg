# One wind reading from a yard anemometer.

std_msgs/Header header    # stamp = measurement time; frame_id = anemometer id
float64 speed             # mean wind speed [m/s], >= 0
float64 direction_from    # direction the wind blows FROM, clockwise from true north [deg]
float64 gust              # gust speed [m/s]; NaN when the sensor gives none
# Authentication (EN 50159 category 3; README "Security"): code over every other field
uint32 sequence                     # increasing per source_id, so repetition, resequencing and deletion are detectable [-]
string source_id                    # identifier of the sending source, as named in the receiver's key file [-]
string key_id                       # identifier of the source's key that made auth_code (two may be valid during a rotation) [-]
uint8[] auth_code                   # Ed25519 signature (64 bytes) over the canonical encoding of every other field [-]; empty = unauthenticated
