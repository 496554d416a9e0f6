"""The graph contract's QoS profiles, and why each topic has the one it has.

State that a late joiner needs (which object lies in the cell, the current plan) is *latched*:
reliable and transient local with depth 1, so a node started or respawned later still learns it.

The cell's episode events and samples are latched too, with history: DDS matches each side of
a publisher and a subscriber on its own, and a message sent when only the publisher's side had
matched is lost to a volatile subscriber (under load a classifier's side can lag by seconds).
The publishers keep a few episodes; the classify nodes request a little more, so that nothing
the publisher still holds is refused by the subscriber's depth. Votes and decisions are volatile:
they matter only to nodes that are up while the episode runs.

Services keep up to 100 requests waiting (``SERVICES``): with ROS's default depth of 10, three
clients sending four probes each at once lost the oldest waiting request at the server.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: scene/object, attention/interest_points, attention/viewpoints, attention/markers.
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

#: What the orchestrator and the bag player offer on cell/episode and cell/samples/*.
CELL_STREAM = QoSProfile(
    depth=50, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

#: What the classify nodes request on those topics: room for a few episodes.
CELL_STREAM_INPUT = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)

#: classify/*/votes and fusion/decision: few messages that must not be lost, room for a whole episode;
#: offered latched, so that a recorder respawned after a crash records those sent while it was down.
VOTES = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.TRANSIENT_LOCAL)

#: What the fusion node, the orchestrator and the bag player hear of them: only what is sent while
#: they listen (a respawned fusion node cannot use the votes of episodes it did not see start).
VOTES_INPUT = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)

#: Every service of the cell, server and client side: requests wait at the server, none is dropped.
SERVICES = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
