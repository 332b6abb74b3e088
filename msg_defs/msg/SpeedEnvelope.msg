# Predicted speed, time and energy envelope (Monte Carlo percentiles) of one cut
# at the report chainages of its route to destination_track: the route's retarders,
# detectors, switches and clearance point in order, then coupling_point (the cut's own
# coupling point, at coupling_chainage). All arrays have one entry per chainage.

# Bit flags of status (several may be set at once)
uint16 STATUS_OK=0                  # no warning
uint16 WIND_STALE=1                 # latest wind observation older than the configured max age
uint16 WIND_MISSING=2               # no wind observation; the configured fallback wind was used
uint16 UPDATED_FROM_MEASUREMENT=4   # envelope updated from a SpeedMeasurement of this cut
uint16 CATCH_UP_RISK=8              # the gap to the preceding cut at catch_up_switch may be too short
uint16 OVERSPEED_RISK=16            # the coupling speed may exceed coupling_speed_limit
uint16 STALL_RISK=32                # the cut may stall before reaching its target
uint16 LOW_ARRIVAL_PROBABILITY=64   # arrival probability at a chainage below the threshold
uint16 LOADING_UNKNOWN_PRIOR=128    # loading_state was LOADING_UNKNOWN; the prior was used
uint16 OVERRIDE_APPLIED=256         # release carried a frontal_area/drag_coefficient override
uint16 TRACK_FILL_STALE=512         # the track's last occupancy report is older than the configured age, or a release contradicts it (track.closed_below_m)
uint16 TRACK_FILL_UNKNOWN=1024      # no occupancy report of the track yet; the configured default free length was used
uint16 NO_FEASIBLE_EXIT_SPEED=2048  # at some retarder no exit speed meets both the overspeed and the stall bound; the configured policy chose the advice
uint16 RETARDER_CANNOT_REACH=4096   # at some retarder the cut may enter slower than its advice (or beyond its energy capacity), so it cannot bring the cut to it

std_msgs/Header header              # stamp = the cut's release time
string cut_id                       # identifier of the cut
string[] chainage_name              # names of the route's report chainages, same order as chainage
float64[] chainage                  # chainage positions [m from the release point]
float64[] speed_p05                 # speed, 5th percentile [m/s]
float64[] speed_p50                 # speed, median [m/s]
float64[] speed_p95                 # speed, 95th percentile [m/s]
# time percentiles are over the whole ensemble: NaN where fewer than p % of the samples arrive
float64[] time_p05                  # time, 5th percentile [s after release]; NaN where fewer than 5 % arrive
float64[] time_p50                  # time, median [s after release]; NaN where fewer than 50 % arrive
float64[] time_p95                  # time, 95th percentile [s after release]; NaN where fewer than 95 % arrive
float64[] energy_p05                # translational kinetic energy, 5th percentile [J]
float64[] energy_p50                # translational kinetic energy, median [J]
float64[] energy_p95                # translational kinetic energy, 95th percentile [J]
float64[] arrival_probability       # share of samples reaching each chainage [-]
float64 wind_along_track            # track-aligned wind used [m/s], positive = tailwind
float64 coupling_speed_limit        # coupling speed limit [m/s]
float64 coupling_overspeed_probability  # P(coupling speed > coupling_speed_limit) [-]
float64 retarder_energy_p50         # energy the route's first retarder must remove to reach its exit speed, median [J]
float64 retarder_energy_p95         # same, 95th percentile [J]
float64 catch_up_gap_p05            # P5 time gap to the preceding cut at catch_up_switch [s]: at a parting switch this
                                    # cut's arrival less the preceding cut's clearing of it and the switch throw time; on
                                    # the same track this cut's arrival at its coupling point less the preceding cut's;
                                    # NaN without a preceding cut (or when this cut does not get there);
                                    # -inf when the preceding cut may stop before it clears the way
string season                       # season whose parameters were used
string calibration_id               # identifier of the calibration used
uint32 samples                      # Monte Carlo sample count [-]
uint16 status                       # bitwise OR of the STATUS_* flags above [-]
string destination_track            # classification track of the route
float64 coupling_chainage           # this cut's coupling point, from the track's fill [m from the release point]
string catch_up_switch              # parting switch of catch_up_gap_p05; the track's name when both cuts go to it; empty without a preceding cut
# Exit-speed advice: one entry per retarder on the route, in route order.  The speed, time and
# energy arrays above assume that each retarder brings the cut to its advice (with its control
# error), so downstream of a retarder they are the prediction under the advice.
string[] retarder_name              # retarder names, in route order
float64[] retarder_chainage         # retarder exit chainages [m from the release point]
float64[] exit_speed_advice         # advised exit speed [m/s]
float64[] exit_speed_low            # feasible exit-speed window, lower end [m/s]; NaN where the window is empty
float64[] exit_speed_high           # feasible exit-speed window, upper end [m/s]; NaN where the window is empty
float64[] retarder_energy_removed_p50  # energy the retarder removes at its advice, median [J]
float64[] retarder_energy_removed_p95  # same, 95th percentile [J]
# Authentication (EN 50159 category 3; README "Security"): code over every other field
uint32 sequence                     # increasing per source_id, so repetition, resequencing and deletion are detectable [-]
string source_id                    # identifier of the sending source, as named in the receiver's key file [-]
string key_id                       # identifier of the source's key that made auth_code (two may be valid during a rotation) [-]
uint8[] auth_code                   # Ed25519 signature (64 bytes) over the canonical encoding of every other field [-]; empty = unauthenticated
