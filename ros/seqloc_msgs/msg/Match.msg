# seqloc_node's answer for one image: the columns of seqloc's results CSV as a message.
Header header            # stamp: the image's stamp; frame_id: the map's position frame (~frame_id)
uint64 query             # 0-based number of the image in the stream (since the last ~reset)
uint32 stream            # streams started so far by ~reset (0 = the first)
string sequence          # the map sequence's name; empty when state is "hidden"
int64 frame              # 0-based frame within that sequence; -1 when hidden
string state             # "real" (a place of the map) or "hidden" (no match)
float64 cost             # node cost of the answer; NaN when the image could not be described
float64 confidence       # in [0, 1], how sure the answer is right; NaN when there is none
bool lost
bool relocalized
uint32 evaluations       # cost evaluations for this query
bool has_position        # the matched map frame has a position
geometry_msgs/Point position  # its x/y metres in the map's frame (z = 0)
float64 localize_seconds # the Localizer's own time for this image (describe + search)
