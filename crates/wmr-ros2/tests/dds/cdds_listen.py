"""Listens to `wmr-ros2 sim` from Cyclone DDS: answers each nav_msgs/Odometry on /odom with a
zero effort command (std_msgs/Float64MultiArray) until the stamp END (s), and writes the first
N odometry messages and joint states, decoded, to OUT (JSON).
usage: python3 cdds_listen.py N END OUT"""
import json
import sys
import time

from ros_types import Float64MultiArray, JointState, Odometry, Peer, take, wait_matched

n, end_s = int(sys.argv[1]), float(sys.argv[2])
peer = Peer()
odom = peer.reader("/odom", Odometry)
joints = peer.reader("/joint_states", JointState)
cmd = peer.writer("/effort_controller/commands", Float64MultiArray)
wait_matched([odom, cmd])
seen, js = [], []
end = time.monotonic() + 30.0
last = -1.0
while last < end_s - 1e-6 and time.monotonic() < end:
    for m in take(odom):
        p, q, tw = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
        seen.append({"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec, "frame": m.header.frame_id,
                     "child": m.child_frame_id, "x": p.x, "y": p.y, "qz": q.z, "qw": q.w, "v": tw.linear.x,
                     "w": tw.angular.z})
        cmd.write(Float64MultiArray(data=[0.0, 0.0]))
        last = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    for j in take(joints):
        js.append({"name": list(j.name), "velocity": list(j.velocity), "sec": j.header.stamp.sec})
    time.sleep(0.0005)
json.dump({"odom": seen[:n], "joint_states": js[:n], "last_stamp": last}, open(sys.argv[3], "w"))
