# SPDX-License-Identifier: Apache-2.0
"""
vibtx_ros.bagio.msgdef: plain ``.msg`` definitions parsed quickly, to rosbags' own types.

The truth is rosbags' PEG parser (``rosbags.typesys.get_types_from_msg``): wherever the quick
parser answers, its ``Typesdict`` must equal rosbags' exactly, on the definitions rosbags
generates for Jazzy's message types, on those the shipped bags store, and on hand-written
texts with comments, tabs, arrays and relative names; texts outside the plain subset
(constants, defaults, bounds, annotations, CR) go to rosbags' parser, errors included.
"""

import pytest
from rosbags.typesys import Stores, TypesysError, get_typestore
from rosbags.typesys import get_types_from_msg as rosbags_types

from conftest import REPO
from vibtx_ros.bagio import mcap
from vibtx_ros.bagio.msgdef import get_types_from_msg, quick_types_from_msg

SEP = '=' * 80
IMU_AS_ROS_SHIPS_IT = f"""# This is a message to hold data from an IMU (Inertial Measurement Unit)
#
# Accelerations should be in m/s^2 (not in g's), and rotational velocity should be in rad/sec

std_msgs/Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance # Row major x, y z
{SEP}
MSG: std_msgs/Header
# Standard metadata for higher-level stamped data types.
builtin_interfaces/Time stamp
\tstring frame_id
{SEP}
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
{SEP}
MSG: geometry_msgs/Quaternion
float64 x
float64 y
float64 z
float64 w
{SEP}
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""

PLAIN = [
    ('sensor_msgs/msg/Imu', IMU_AS_ROS_SHIPS_IT),
    ('pkg/msg/Odd', 'Header h\ntime t\nduration d\nVector3 rel\npkg2/Thing abs\n'
                    'int8x named_like_a_base\nuint8[] data  # trailing\nstring[2] two#c\n'
                    '  \t float32[+3] padded\t\n\n# only a comment\nother/foo lower_name'),
    ('pkg/msg/Empty', ''),
    ('pkg/msg/NoNewline', 'float64 x'),
]
NOT_PLAIN = [
    'int32 A=1\nfloat64 x\n',             # a constant
    'float64 x 1.5\n',                   # a default value
    'string<=5 s\n',                     # a bounded string
    'float64[<=3] v\n',                  # a bounded sequence
    '@verbatim\nfloat64 x\n',            # an annotation
    'float64 x\r\nfloat64 y\r\n',        # carriage returns
    f'float64 x\n{SEP}\n',              # a separator with nothing after it
    'float64[ x\n',                      # does not parse at all
    'float64 x-1\n',
]


def _check(text: str, name: str):
    """Return the quick parse (None when it hands over), checked against rosbags'."""
    got = quick_types_from_msg(text, name)
    try:
        want = rosbags_types(text, name)
    except TypesysError:
        want = None
    if got is not None:
        assert got == want, name
    return got


@pytest.mark.parametrize('name,text', PLAIN, ids=[n for n, _ in PLAIN])
def test_plain_texts_give_rosbags_types(name, text):
    assert _check(text, name) is not None
    assert get_types_from_msg(text, name) == rosbags_types(text, name)


@pytest.mark.parametrize('text', NOT_PLAIN)
def test_other_texts_go_to_rosbags_parser(text):
    assert _check(text, 'pkg/msg/T') is None
    try:
        want = rosbags_types(text, 'pkg/msg/T')
    except TypesysError as exc:
        with pytest.raises(TypesysError, match='Could not parse'):
            get_types_from_msg(text, 'pkg/msg/T')
        assert 'Could not parse' in str(exc)
    else:
        assert get_types_from_msg(text, 'pkg/msg/T') == want


def test_jazzy_definitions_and_the_shipped_bags_give_rosbags_types():
    store = get_typestore(Stores.ROS2_JAZZY)
    names = [n for n in store.fielddefs
             if n.split('/')[0] in ('std_msgs', 'geometry_msgs', 'sensor_msgs',
                                    'builtin_interfaces', 'nav_msgs')]
    quick = {}
    for name in names:
        text, _ = store.generate_msgdef(name, ros_version=2)
        quick[name] = _check(text, name) is not None
    assert len(names) > 60 and sum(quick.values()) > 0.6 * len(names)
    for name in ('sensor_msgs/msg/Imu', 'geometry_msgs/msg/WrenchStamped',
                 'geometry_msgs/msg/Vector3Stamped', 'std_msgs/msg/Float64'):
        assert quick[name]
    seen = 0
    for file in sorted(REPO.glob('bags/*/*.mcap')):
        for item in mcap.Walker(file, verify_crc=False):
            if isinstance(item, mcap.Schema) and item.encoding == 'ros2msg':
                assert _check(item.data.decode(), item.name) is not None
                seen += 1
            elif isinstance(item, mcap.Batch):
                break
    assert seen >= 2
