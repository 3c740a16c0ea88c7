"""Read ROS bags and MCAP files into seawatch messages; the topic layout of seawatch bags.

Input: a ROS 2 MCAP file (recorded by the simulator, ``simulate`` command, or by any ROS 2
recorder), a rosbag2 directory (MCAP or sqlite3 storage) or a ROS 1 ``.bag`` file.
Output: core messages (``CameraFrame``, ``PointCloud``, ``RadarSweep``, ``NavState``), the sim
types ``ImuSample`` and ``AisSentence``, and ground truth as :class:`Truth` / :class:`TruthMask`,
in log-time order. Message mappings are in :mod:`seawatch.io.rosmsgs`.

Modules: :mod:`.reader` (:class:`BagReader`: conversion, embedded scenario and config,
statistics), :mod:`.sources` (the events of a bag of any format, and the direct reading of
ROS 1 and sqlite3 bags that ``rosbags`` cannot open), :mod:`.mcap_records` (the walk over an
MCAP file's records with the ``mcap`` library, and what it keeps of its own and why),
:mod:`.routing` (topic -> conversion and sensor), :mod:`.layout` (:class:`BagLayout`, the
topic names), :mod:`.messages` (:class:`Truth`, :class:`TruthMask`, :class:`UndecodedFrame`),
:mod:`.errors` (:class:`BagError`, :class:`BagWarning`, :class:`Damage`). The IMU attitude
merged into each GNSS fix is :class:`seawatch.geometry.attitude.AttitudeMerge`.

Reading MCAP. Records are decoded by the ``mcap`` library (``mcap.stream_reader``,
``mcap.records``; chunk decompression and CRC by its ``breakup_chunk``; the summary by
``make_reader``), on a loop of our own over the records (:mod:`.mcap_records`) so that a file
*cut off mid-write* (no summary, no footer, a partial last record) is read up to the cut (the
complete messages of the cut chunk included) and a chunk with a bad CRC or bad compression is
skipped, named by its offset and counted, and reading goes on with the next chunk. Types are
deserialised with a `rosbags` typestore built from the schemas embedded in the file
(``ros2msg`` or ``ros2idl``), so any ROS 2 MCAP file reads, not only ours; a schema in another
encoding (protobuf, ...) is reported once, in ``stats["unsupported_encodings"]``. Messages are
yielded in log-time order: each chunk is sorted, and messages are held until a later chunk
starts after them (chunks written by a recorder start in time order; a message that arrives
after a later one was yielded is still yielded, and counted in ``stats["out_of_order"]``).

ROS 1 and sqlite3. rosbag2 sqlite3 directories and ROS 1 bags are read through
``rosbags.highlevel.AnyReader`` (which sorts by time itself) when it can open them. A ROS 1
bag cut before its index (which the recorder writes last) is read record by record with
``rosbags``' record parsing, up to the cut; a bag on which ``rosbags`` stops part-way (a
damaged chunk) is read on from its records, without yielding a message twice, and the damaged
chunk's loss is counted from the index. A sqlite3 database that ``rosbags`` cannot open (cut:
"database disk image is malformed"; no ``metadata.yaml``; a bare ``.db3``) or that ends inside
a page is opened read-only and its rows are read in id order up to the damage; what the cut
lost is counted from ``metadata.yaml``'s message count when there is one.

Topics -> sensors. A :class:`BagLayout` built from the platform config (the ``config``
argument, else the one a seawatch bag embeds) says which topic belongs to which sensor and in
which role; ``topic_map`` (topic -> sensor name) overrides it; topics in neither are converted
by message type with the topic as the sensor name. Layout of a seawatch bag:

==================================  ===================================  =======================
topic                               type                                 what
==================================  ===================================  =======================
camera ``topic``                    sensor_msgs/msg/CompressedImage      JPEG frames
sibling ``camera_info``             sensor_msgs/msg/CameraInfo           one per frame
lidar / mmWave ``topic``            sensor_msgs/msg/PointCloud2
marine radar ``topic``              seawatch_msgs/msg/RadarSweep         spokes of one sweep
marine radar ``topic`` + ``/points``  sensor_msgs/msg/PointCloud2        cloud derived from it
IMU ``topic``                       sensor_msgs/msg/Imu
GNSS ``topic``                      sensor_msgs/msg/NavSatFix
sibling ``vel`` of the GNSS topic   geometry_msgs/msg/TwistStamped       ENU velocity, body rates
AIS ``topic``                       nmea_msgs/msg/Sentence               AIVDM sentences
``/tf_static``                      tf2_msgs/msg/TFMessage               sensor mounts (latched)
``/tf``                             tf2_msgs/msg/TFMessage               map -> base_link, 20 Hz
``/truth/<sensor>`` (+``/points``)  std_msgs/msg/String                  JSON ground truth
``/truth/<sensor>/mask[/<name>]``   sensor_msgs/msg/CompressedImage      PNG truth masks
``/truth/world``                    std_msgs/msg/String                  all objects, 10 Hz
``/sim/scenario``                   std_msgs/msg/String                  scenario + config (latched)
==================================  ===================================  =======================

A *sibling* topic replaces the last name of the image topic (after removing an
image_transport ``/compressed`` suffix), as ROS drivers do: ``/camera/front/image_raw/compressed``
-> ``/camera/front/camera_info``, ``/gnss/fix`` -> ``/gnss/vel``; when two sensors would
share a sibling, ``<topic>/camera_info`` (``<topic>/vel``) is used instead.

Cost controls (all outputs are the same as a full read's, only less is done):
``truth`` takes a collection of sensor names (``"world"`` for ``/truth/world``) to parse only
those truth streams; ``sensors`` yields only those sensors' messages, and the others are not
deserialised (IMU samples still are, for the attitude merged into GNSS fixes); and
``decode_images`` (``False`` or a callable ``(stamp_ns, sensor) -> bool``) leaves JPEG/PNG
frames undecoded as :class:`UndecodedFrame` (``.decode()`` gives the :class:`CameraFrame` a
full read gives). An undecoded frame's header is still checked (Pillow), so a frame without a
readable image header is counted ``corrupt`` and skipped as in a full read; damage further into
the compressed data shows only when the frame is decoded.

Statistics (``reader.stats``, reset at each iteration): ``counts`` (messages read per topic),
``yielded`` (messages yielded per topic), ``corrupt`` (messages lost to damage and skipped:
undecodable images, point clouds or messages, every message of a skipped chunk whose count the
file gives, messages whose channel no readable record defines), ``dropped_points`` (non-finite
points removed), ``truncated`` (the file ended without its footer or index, or inside a
record or page), ``corrupt_chunks`` (chunks skipped), ``corrupt_chunks_uncounted`` (of these,
those whose message count is unknown because the index that would give it is lost: their
messages are not in ``corrupt``), ``damage`` (one :class:`Damage` dict per damaged place:
``file``, byte ``offset``, ``kind`` ``cut`` / ``chunk`` / ``record``, ``what``,
``lost_messages`` or ``None`` where unknown), ``unknown_topics`` (topics with a message type
that has no conversion), ``unsupported_encodings``, ``out_of_order``. Every skipped message
and every damaged place also raises a :class:`BagWarning` naming the file (and the offset).
"""

from seawatch.io.bag.errors import BagError, BagWarning, Damage
from seawatch.io.bag.layout import (
    METADATA_NAME,
    SCENARIO_TOPIC,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    TRUTH_PREFIX,
    WORLD_TRUTH_TOPIC,
    BagLayout,
    mask_topic,
    truth_topic,
)
from seawatch.io.bag.messages import Truth, TruthMask, UndecodedFrame
from seawatch.io.bag.reader import (
    EMBEDDED_WINDOW_NS,
    BagReader,
    config_from_bag,
    read_bag,
    scenario_from_bag,
)

__all__ = [
    "EMBEDDED_WINDOW_NS",
    "METADATA_NAME",
    "SCENARIO_TOPIC",
    "TF_TOPIC",
    "TF_STATIC_TOPIC",
    "TRUTH_PREFIX",
    "WORLD_TRUTH_TOPIC",
    "BagError",
    "BagWarning",
    "BagLayout",
    "Damage",
    "Truth",
    "TruthMask",
    "BagReader",
    "UndecodedFrame",
    "read_bag",
    "scenario_from_bag",
    "config_from_bag",
    "truth_topic",
    "mask_topic",
]
