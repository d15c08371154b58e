"""Output topic names when a bag is played: `--strip-namespace`, `--remap FROM:=TO`, `--namespace` (no ROS).

A bag's topics are absolute (rosbag2 records fully qualified names). Each played topic is named, in
this order:

1. `--remap FROM:=TO`: FROM is the bag's own name (the leading '/' may be left out); the topic is
   published as TO. TO is a name inside the namespace of step 3: `odom` and `/odom` are the same.
2. Otherwise `--strip-namespace PREFIX`: a topic under PREFIX loses it
   (`/j100_0000/platform/odom` -> `/platform/odom`); topics outside PREFIX keep their names.
3. `--namespace NS`: every name from steps 1-2 goes under /NS (`/odom` -> `/NS/odom`), except the
   global topics (GLOBAL_TOPICS), which stay as they are; so a stripped `/j100_0000/tf_static` is
   the global `/tf_static`, and the stack started with `ganav-ros launch --namespace NS` hears the
   rest.

Bad values are one GanavError line naming the value: a remap without a FROM or TO, a name that is
not a ROS topic name, a FROM that is not in the bag or given twice, a PREFIX no bag topic is under,
and two played topics that end up on one name.
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field

from ..errors import GanavError

# Absolute in every ROS 2 graph: never moved under a namespace.
GLOBAL_TOPICS = ("/tf", "/tf_static", "/clock", "/diagnostics", "/rosout", "/parameter_events")
# ROS 2 topic names without substitutions: tokens of letters, digits and '_', none starting with a digit.
_NAME = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*")
_RULE = "letters, digits, _ and /, no token starting with a digit"


def absolute(name: str, what: str) -> str:
    """`name` with one leading '/'; GanavError naming `what` when it is not a topic name."""
    name = str(name).strip()
    if not _NAME.fullmatch(name):
        raise GanavError(f"{what}: {name!r} is not a topic name ({_RULE})")
    return "/" + name.lstrip("/")


def parse_remap(text: str) -> tuple[str, str]:
    """`FROM:=TO` -> (absolute FROM, absolute TO)."""
    what = f"--remap {text!r}"
    if text.count(":=") != 1:
        raise GanavError(f"{what}: write FROM:=TO (one ':='), e.g. /j100_0000/platform/odom/filtered:=/odom")
    source, target = (part.strip() for part in text.split(":="))
    if not source:
        raise GanavError(f"{what}: FROM is empty; write FROM:=TO with FROM a topic of the bag")
    if not target:
        raise GanavError(f"{what}: TO is empty; write FROM:=TO with TO the topic to publish on")
    return absolute(source, f"{what}: FROM"), absolute(target, f"{what}: TO")


def _listing(names: Iterable[str], most: int = 12) -> str:
    names = sorted(names)
    shown = ", ".join(names[:most])
    return shown + (f" ... ({len(names) - most} more)" if len(names) > most else "") if names else "none"


@dataclass(frozen=True)
class TopicMap:
    """Bag topic -> output topic; build it with `TopicMap.build`."""

    remaps: dict[str, str] = field(default_factory=dict)  # bag name -> name before the namespace
    strip: str | None = None  # absolute prefix, no trailing '/'
    namespace: str | None = None  # absolute, no trailing '/'

    @classmethod
    def build(cls, bag_topics: Iterable[str], remaps: Iterable[str] = (), namespace: str | None = None,
              strip_namespace: str | None = None) -> TopicMap:
        """Parse and check the flags against the bag's topic names."""
        bag_topics = set(bag_topics)
        rules: dict[str, str] = {}
        for text in remaps or ():
            source, target = parse_remap(text)
            if source not in bag_topics:
                raise GanavError(f"--remap {text!r}: {source} is not in the bag; it has {_listing(bag_topics)}")
            if source in rules:
                raise GanavError(f"--remap {text!r}: {source} is remapped twice (also to {rules[source]})")
            rules[source] = target
        strip = None
        if strip_namespace not in (None, ""):
            strip = absolute(str(strip_namespace).strip().rstrip("/"), "--strip-namespace")
            if not any(t.startswith(strip + "/") for t in bag_topics):
                spaces = {"/" + t.strip("/").split("/")[0] for t in bag_topics if t.strip("/").count("/")}
                raise GanavError(f"--strip-namespace {strip_namespace!r}: no topic of the bag is under {strip}; "
                                 f"its top-level namespaces are {_listing(spaces)}")
        ns = None
        if namespace not in (None, ""):
            ns = absolute(str(namespace).strip().rstrip("/"), "--namespace")
        return cls(rules, strip, ns)

    def __call__(self, topic: str) -> str:
        """The output name of bag topic `topic`."""
        name = self.remaps.get(topic)
        if name is None:
            name = topic
            if self.strip and topic.startswith(self.strip + "/"):
                name = topic[len(self.strip):]
        if self.namespace and name not in GLOBAL_TOPICS:
            name = self.namespace + name
        return name

    def resolve(self, topics: Iterable[str]) -> dict[str, str]:
        """{bag topic: output topic} for the played topics; two on one output name are refused."""
        names: dict[str, str] = {}
        taken: dict[str, str] = {}
        for topic in sorted(set(topics)):
            out = self(topic)
            if out in taken:
                raise GanavError(f"{taken[out]} and {topic} would both be published on {out}; remap one of "
                                 "them or leave one out with --topics")
            taken[out] = topic
            names[topic] = out
        return names

    @property
    def identity(self) -> bool:
        return not (self.remaps or self.strip or self.namespace)
