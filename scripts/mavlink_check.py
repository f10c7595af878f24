"""pymavlink as the two autopilots of the MAVLink companion bridge (scripts/mavlink-check.sh).

mavlink_check.py ADDR TRACE DECISIONS   fly the 30 slots against the bridge at ADDR
mavlink_check.py --counters STDERR       check the bridge's final counters

Frames: the area's x is east and y north; LOCAL_POSITION_NED is (north, east) = (y, x), and a
setpoint's (vx, vy) is (north, east) as well. A move m = 1..8 flies at angle (m - 1) * 45°
counter-clockwise from east, m = 0 hovers (onboard::moves).
"""
import json
import math
import os
import sys

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402

SILENT_FROM = 21   # UAV 1 stops reporting from this slot on
LOSS_SLOTS = 3     # the bridge's --loss-slots
SLOTS = 30
ORIGIN = (47.0, 8.0)
GLOBAL_ONLY = 10   # the slot UAV 1 reports by GLOBAL_POSITION_INT alone


def fail(msg):
    sys.exit(f"error: {msg}")


def counters(path):
    last = open(path).read().strip().splitlines()[-1]
    c = json.loads(last)
    # Garbage, a message of no known dialect and a CRC failure: one ignored datagram each.
    if c["ignored"] != 3:
        fail(f"the bridge ignored {c['ignored']} datagrams, not the 3 bad ones sent: {c}")
    if c["decisions"] != SLOTS or c["decoded"] < 2 * SLOTS:
        fail(f"counters {c}")
    print(f"mavlink: counters {c}: the 3 bad datagrams ignored and counted")


def slots_of(trace):
    out = {}
    for line in open(trace):
        r = json.loads(line)
        if r.get("kind") == "slot" and r["episode"] == 0:
            out[r["t"]] = {u["id"]: u for u in r["uavs"]}
    return out


def expected_velocity(u):
    m = u["move"]
    if m == 0:
        return 0.0, 0.0
    a = math.radians((m - 1) * 45.0)
    s = u["speed"]
    return s * math.sin(a), s * math.cos(a)  # (north, east)


def main(addr, trace, decisions_path):
    slots = slots_of(trace)
    own = mavutil.mavlink_connection(f"udpout:{addr}", source_system=1, source_component=1)
    partner = mavutil.mavlink_connection(f"udpout:{addr}", source_system=2, source_component=1)
    for c in (own, partner):
        c.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                             mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0,
                             mavutil.mavlink.MAV_STATE_ACTIVE)
    own.mav.timesync_send(0, 123456789)
    ts = own.recv_match(type="TIMESYNC", blocking=True, timeout=5)
    if ts is None or ts.ts1 != 123456789 or ts.tc1 == 0:
        fail(f"no TIMESYNC reply echoing ts1: {ts}")
    print("mavlink: TIMESYNC answered (ts1 echoed, tc1 the bridge's clock)")
    # Three datagrams the bridge must ignore and count: garbage, a MAVLink 2 frame of a message
    # id no dialect knows (0xFFFE), and a heartbeat with a corrupted byte (its CRC fails).
    own.write(b"\xfd\x09garbage-not-mavlink\x00\x01")
    own.write(bytes([0xFD, 2, 0, 0, 7, 1, 1, 0xFE, 0xFF, 0x00, 0xAA, 0xBB, 0x12, 0x34]))
    hb = own.mav.heartbeat_encode(mavutil.mavlink.MAV_TYPE_QUADROTOR,
                                  mavutil.mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4)
    raw = bytearray(hb.pack(own.mav))
    raw[12] ^= 0x40
    own.write(bytes(raw))
    got = []
    for t in range(1, SLOTS + 1):
        # Slot t starts at (t - 1) tau; the partner's clock runs 7 h ahead of the own one (the
        # bridge ages reports by arrival, not by their senders' clocks).
        ms = 1000 * (t - 1)
        if t < SILENT_FROM:
            p = slots[t][1]
            north, east = p["y"], p["x"]
            lat = ORIGIN[0] + math.degrees(north / 6371000.0)
            lon = ORIGIN[1] + math.degrees(east / (6371000.0 * math.cos(math.radians(ORIGIN[0]))))
            partner.mav.global_position_int_send(ms + 25_200_000, int(round(lat * 1e7)),
                                                 int(round(lon * 1e7)), 50000, 50000, 0, 0, 0, 0)
            if t != GLOBAL_ONLY:
                # The exact local report of the same time replaces the projected one.
                partner.mav.local_position_ned_send(ms + 25_200_000, north, east, -50.0, 0, 0, 0)
        me = slots[t][0]
        own.mav.local_position_ned_send(ms, me["y"], me["x"], -50.0, 0, 0, 0)
        while True:
            # The bridge streams the current setpoint between decisions: wait for this slot's.
            sp = own.recv_match(type="SET_POSITION_TARGET_LOCAL_NED", blocking=True, timeout=10)
            if sp is None:
                fail(f"slot {t}: no setpoint")
            if sp.time_boot_ms == ms:
                break
        if sp.target_system != 1:
            fail(f"slot {t}: setpoint {sp.to_dict()}")
        if sp.coordinate_frame != mavutil.mavlink.MAV_FRAME_LOCAL_NED or sp.type_mask & 0b111000 != 0:
            fail(f"slot {t}: not a local NED velocity setpoint: {sp.to_dict()}")
        got.append((t, sp.vx, sp.vy))
    decisions = [json.loads(line) for line in open(decisions_path)]
    if [d["slot"] for d in decisions] != list(range(1, SLOTS + 1)):
        fail(f"the bridge logged slots {[d['slot'] for d in decisions]}")
    same = 0
    for (t, vx, vy) in got:
        if t >= SILENT_FROM or t == GLOBAL_ONLY:
            continue
        want = expected_velocity(slots[t][0])
        if abs(vx - want[0]) > 1e-4 or abs(vy - want[1]) > 1e-4:
            fail(f"slot {t}: setpoint ({vx}, {vy}) but host-sim flew move {slots[t][0]['move']} = {want}")
        same += 1
    print(f"mavlink: slots 1-{SILENT_FROM - 1} but {GLOBAL_ONLY}: every setpoint pymavlink decodes is "
          f"the move host-sim flew ({same} of {same})")
    for d in decisions:
        t = d["slot"]
        me = slots[t][0]
        if abs(d["own"][0] - me["x"]) > 1e-3 or abs(d["own"][1] - me["y"]) > 1e-3:
            fail(f"slot {t}: the bridge's own position {d['own']} is not the reported ({me['x']}, {me['y']})")
        last = slots[min(t, SILENT_FROM - 1)][1]
        age = max(0, t - (SILENT_FROM - 1))
        if t < SILENT_FROM + LOSS_SLOTS:
            if len(d["neighbors"]) != 1:
                fail(f"slot {t}: neighbours {d['neighbors']}, expected UAV 1")
            nid, nx, ny, nage = d["neighbors"][0]
            tol = 0.05 if t == GLOBAL_ONLY else 1e-3   # 1e-7 degrees is about a centimetre
            if nid != 1 or abs(nx - last["x"]) > tol or abs(ny - last["y"]) > tol or nage != age:
                fail(f"slot {t}: neighbour {d['neighbors'][0]}, expected UAV 1 at "
                     f"({last['x']}, {last['y']}), {age} slots old")
        elif d["neighbors"]:
            fail(f"slot {t}: UAV 1 still in the view: {d['neighbors']}")
        lost = t >= SILENT_FROM + LOSS_SLOTS
        if d["rule_prior"] != lost:
            fail(f"slot {t}: rule prior {d['rule_prior']}; the monitor hands a lost partner's "
                 f"slots to it, and only those here")
    print(f"mavlink: the view holds the reported positions (slot {GLOBAL_ONLY}: GLOBAL_POSITION_INT "
          f"alone, within a centimetre); UAV 1 silent from slot {SILENT_FROM} on: its last report, "
          f"aging, to slot {SILENT_FROM + LOSS_SLOTS - 1}, then a lost partner: out of the view and "
          f"the rule prior deciding (the liveness monitor)")

if __name__ == "__main__":
    if sys.argv[1] == "--counters":
        counters(sys.argv[2])
    else:
        main(*sys.argv[1:4])
