"""ganav_core.bags.topic_map (no ROS): the names `ganav-ros replay` publishes on, and one line per bad value."""
import pytest

from ganav_core.bags.topic_map import GLOBAL_TOPICS, TopicMap, parse_remap
from ganav_core.errors import GanavError

BAG = ["/j100_0000/platform/odom/filtered", "/j100_0000/sensors/camera_0/color/image", "/j100_0000/tf_static",
       "/j100_0000/diagnostics", "/other/pose", "/odom"]


def test_remap_then_strip_then_namespace():
    names = TopicMap.build(BAG, ["/j100_0000/platform/odom/filtered:=odom_ekf",
                                 "j100_0000/sensors/camera_0/color/image:=/camera/image_raw"],
                           namespace="robot1/", strip_namespace="/j100_0000/").resolve(BAG)
    assert names == {
        "/j100_0000/platform/odom/filtered": "/robot1/odom_ekf",  # relative TO: inside the namespace
        "/j100_0000/sensors/camera_0/color/image": "/robot1/camera/image_raw",  # absolute TO: inside it too
        "/j100_0000/tf_static": "/tf_static",  # stripped to a global topic: stays global
        "/j100_0000/diagnostics": "/diagnostics",
        "/other/pose": "/robot1/other/pose",  # outside the prefix: not stripped, but namespaced
        "/odom": "/robot1/odom"}


def test_no_flags_is_the_identity_and_each_flag_alone():
    assert TopicMap.build(BAG).resolve(BAG) == {t: t for t in BAG}
    assert TopicMap.build(BAG).identity
    assert TopicMap.build(BAG, namespace="r")("/tf_static") == "/tf_static"
    assert TopicMap.build(BAG, namespace="/r")("/odom") == "/r/odom"
    assert TopicMap.build(BAG, strip_namespace="j100_0000")("/j100_0000/platform/odom/filtered") == \
        "/platform/odom/filtered"
    remapped = TopicMap.build(BAG, ["/odom:=/wheel/odom"], strip_namespace="/j100_0000")
    assert remapped("/odom") == "/wheel/odom" and remapped("/j100_0000/diagnostics") == "/diagnostics"
    assert set(GLOBAL_TOPICS) >= {"/tf", "/tf_static", "/clock", "/diagnostics"}


def test_a_prefix_matches_whole_tokens_only():
    names = TopicMap.build(["/j100_0000/odom", "/j100_00001/odom"], strip_namespace="/j100_0000")
    assert names("/j100_0000/odom") == "/odom" and names("/j100_00001/odom") == "/j100_00001/odom"


@pytest.mark.parametrize("kwargs, message", [
    ({"remaps": ["a:="]}, "--remap 'a:=': TO is empty"),
    ({"remaps": [":=b"]}, "--remap ':=b': FROM is empty"),
    ({"remaps": ["/odom"]}, "--remap '/odom': write FROM:=TO"),
    ({"remaps": ["a:=b:=c"]}, "--remap 'a:=b:=c': write FROM:=TO (one ':=')"),
    ({"remaps": ["/nope:=/x"]}, "--remap '/nope:=/x': /nope is not in the bag; it has /j100_0000/diagnostics"),
    ({"remaps": ["/odom:=/2odom"]}, "--remap '/odom:=/2odom': TO: '/2odom' is not a topic name"),
    ({"remaps": ["/odom:=a b"]}, "TO: 'a b' is not a topic name"),
    ({"remaps": ["/odom:=/a", "odom:=/b"]}, "--remap 'odom:=/b': /odom is remapped twice (also to /a)"),
    ({"strip_namespace": "/a200_0000"}, "--strip-namespace '/a200_0000': no topic of the bag is under /a200_0000; "
                                        "its top-level namespaces are /j100_0000, /other"),
    ({"strip_namespace": "/"}, "--strip-namespace: '' is not a topic name"),
    ({"namespace": "robot 1"}, "--namespace: 'robot 1' is not a topic name"),
    ({"namespace": "~/r"}, "--namespace: '~/r' is not a topic name"),
])
def test_bad_values_are_one_line_naming_them(kwargs, message):
    with pytest.raises(GanavError) as err:
        TopicMap.build(BAG, **kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_two_topics_on_one_name_are_refused():
    names = TopicMap.build(BAG, strip_namespace="/j100_0000", remaps=["/other/pose:=/platform/odom/filtered"])
    with pytest.raises(GanavError, match=r"/j100_0000/platform/odom/filtered and /other/pose would both be "
                                         r"published on /platform/odom/filtered"):
        names.resolve(BAG)
    names.resolve([t for t in BAG if t != "/other/pose"])  # fine once one is left out


def test_parse_remap_trims_and_makes_names_absolute():
    assert parse_remap(" a/b := c ") == ("/a/b", "/c")
