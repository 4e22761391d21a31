"""Drives `wmr-ros2 track` from Cyclone DDS: publishes each state of IN (JSON) as
nav_msgs/Odometry on /odom (and, with wheel speeds, sensor_msgs/JointState on /joint_states),
waits for the command it answers with, and writes the commands to OUT (JSON).
usage: python3 cdds_drive.py IN OUT"""
import json
import sys
import time

from ros_types import (Float64MultiArray, Header, JointState, Odometry, Peer, Quaternion, Time,
                       TwistStamped, take, wait_matched)

spec = json.load(open(sys.argv[1]))
peer = Peer()
odom = peer.writer("/odom", Odometry)
entities = [odom]
joints = None
if spec["level"] == "effort":
    joints = peer.writer("/joint_states", JointState)
    cmd = peer.reader("/effort_controller/commands", Float64MultiArray)
    entities += [joints, cmd]
else:
    cmd = peer.reader("/cmd_vel", TwistStamped)
    entities.append(cmd)
wait_matched(entities)
out = []
for s in spec["states"]:
    stamp = Time(sec=s["sec"], nanosec=s["nanosec"])
    if joints is not None:
        joints.write(JointState(header=Header(stamp=stamp), name=spec["joints"], velocity=s["wheels"]))
        time.sleep(0.002)
    m = Odometry(header=Header(stamp=stamp, frame_id="odom"), child_frame_id="base_link")
    m.pose.pose.position.x = s["x"]
    m.pose.pose.position.y = s["y"]
    m.pose.pose.orientation = Quaternion(x=0.0, y=0.0, z=s["qz"], w=s["qw"])
    m.twist.twist.linear.x = s["v"]
    m.twist.twist.angular.z = s["w"]
    odom.write(m)
    end = time.monotonic() + 5.0
    got = []
    while not got and time.monotonic() < end:
        got = take(cmd)
        time.sleep(0.0005)
    if not got:
        raise SystemExit("no command for the state at %d.%09d" % (s["sec"], s["nanosec"]))
    c = got[-1]
    if spec["level"] == "effort":
        out.append({"data": list(c.data)})
    else:
        out.append({"v": c.twist.linear.x, "w": c.twist.angular.z, "frame": c.header.frame_id,
                    "sec": c.header.stamp.sec, "nanosec": c.header.stamp.nanosec})
json.dump(out, open(sys.argv[2], "w"))
