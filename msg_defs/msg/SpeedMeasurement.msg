# A speed measured for a cut by a track-side detector (radar, wheel sensors).

std_msgs/Header header    # stamp = measurement time
string cut_id             # identifier of the measured cut
string detector_id        # identifier of the detector
float64 chainage          # detector position [m from the release point]
float64 speed             # measured speed [m/s]
