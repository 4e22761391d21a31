"""Lists what the DDS participants on domain 0 announce about their endpoints, as Eclipse Cyclone
DDS reads it from discovery (the builtin topics DCPSPublication and DCPSSubscription): topic,
type, reliability, durability, history and USER_DATA of every endpoint on a ROS topic (`rt/...`),
and the participants' USER_DATA, for SECONDS seconds, into OUT (JSON). A policy that an endpoint
does not announce reads as Cyclone's default (history: keep-last 1).
usage: python3 cdds_endpoints.py SECONDS OUT"""
import json
import sys
import time

from cyclonedds.builtin import (BuiltinDataReader, BuiltinTopicDcpsParticipant, BuiltinTopicDcpsPublication,
                                BuiltinTopicDcpsSubscription)
from cyclonedds.core import Policy
from cyclonedds.domain import DomainParticipant

dp = DomainParticipant(0)
readers = {
    "participant": BuiltinDataReader(dp, BuiltinTopicDcpsParticipant),
    "publication": BuiltinDataReader(dp, BuiltinTopicDcpsPublication),
    "subscription": BuiltinDataReader(dp, BuiltinTopicDcpsSubscription),
}


def policy(qos, p):
    return str(qos[p]) if p in qos else None


def user_data(qos):
    if Policy.Userdata not in qos:
        return None
    return bytes(qos[Policy.Userdata].data).decode("utf-8", "replace")


seen = {}
end = time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    for kind, r in readers.items():
        for s in r.take(N=100):
            if kind == "participant":
                seen[str(s.key)] = {"kind": kind, "user_data": user_data(s.qos)}
            elif s.topic_name.startswith("rt/"):
                q = s.qos
                seen[str(s.key)] = {
                    "kind": kind, "topic": s.topic_name, "type": s.type_name,
                    "reliability": policy(q, Policy.Reliability), "durability": policy(q, Policy.Durability),
                    "history": policy(q, Policy.History), "user_data": user_data(q),
                }
    time.sleep(0.05)
json.dump(list(seen.values()), open(sys.argv[2], "w"), indent=1)
