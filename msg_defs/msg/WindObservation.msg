# One wind reading from a yard anemometer.

std_msgs/Header header    # stamp = measurement time; frame_id = anemometer id
float64 speed             # mean wind speed [m/s], >= 0
float64 direction_from    # direction the wind blows FROM, clockwise from true north [deg]
float64 gust              # gust speed [m/s]; NaN when the sensor gives none
