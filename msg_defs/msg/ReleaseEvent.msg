# A cut (one or more coupled wagons) released at the hump crest.

# Values of loading_state
uint8 LOADING_UNKNOWN=0   # loading state not known; the configured prior is used
uint8 LOADING_EMPTY=1     # the cut is empty
uint8 LOADING_LOADED=2    # the cut is loaded

std_msgs/Header header    # stamp = time the cut passed the release point
string cut_id             # identifier of the cut
uint32 sequence           # increasing per release source, so gaps and duplicates are detectable [-]
float64 speed             # release speed [m/s]
float64 mass              # cut mass [kg]
uint16 wagon_count        # number of wagons in the cut [-]
uint8 loading_state       # one of the LOADING_* constants [-]
float64 frontal_area      # optional override [m^2]; NaN = use the configured value
float64 drag_coefficient  # optional override [-]; NaN = use the configured value
string destination_track   # classification track the cut is routed to; a later event with the same cut_id, a higher sequence and another track re-routes it
# Authentication (EN 50159 category 3; README "Security"): code over every other field
string source_id                    # identifier of the sending source, as named in the receiver's key file [-]
string key_id                       # identifier of the source's key that made auth_code (two may be valid during a rotation) [-]
uint8[] auth_code                   # Ed25519 signature (64 bytes) over the canonical encoding of every other field [-]; empty = unauthenticated
