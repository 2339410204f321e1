#!/usr/bin/python3
"""The monitor (services/monitor) against a real short distributed run, with a
client written from the Foxglove WebSocket protocol's spec (ws-protocol
docs/spec.md) on python3-websockets.

    monitor_test.py BUILD_DIR SOURCE_DIR

deploy/run_local.py --live 0 trains 192 episodes (4 environments, 100 slots,
no random failure; the checks of the bad clients need the run alive for a
few seconds, and 48 episodes once ended within them on CI's machine) and SIGKILLs actor 2 at episode 8, slot 60. A client:
- is answered with the subprotocol foxglove.websocket.v1, then serverInfo,
  then advertise of exactly /fleet, /users, /metrics, /health, /learner (JSON,
  with a JSON Schema each);
- subscribes and gets binary message data frames (opcode 0x01, its
  subscription id, a receive time in ns) whose JSON is the fleet: the GBS at
  the configured (500, 500, 25) m, 4 UAVs, 140 users inside the 1000 m area,
  each served by one node (the nodes' counts add up to 140 and match the
  users' own serving nodes); UAV 2 is alive in every frame before the kill
  and failed in every frame after it in its iteration, and actor 2's health
  says not present there; the launcher starts it again as the next
  iteration begins, and from there it is present and its UAV alive;
- sees the learner's progress reach 192 of 192 episodes.
Bad clients are closed, and only they: malformed JSON and a binary message
(status, then close code 1008), an oversized message (1009); an unsubscribed
client gets nothing while a subscribed one gets frames in the same window.
A client asking for no subprotocol is refused (HTTP 400). Over HTTP the page
and its script are served, an unknown path is 404, and a fault request is
403 without --allow-faults.

In a second run, the monitor frozen past its DDS lease (SIGSTOP 1.5 s, as a
starved or paused process): it logs the freeze and rejoins DDS as a new
participant, once per freeze logged (its summary's dds_rejoins), and the client connected
before the freeze, on the same WebSocket, gets fleet frames of later
episodes than any before it, and the learner's progress past it. Without
the rejoin a reader's participant was not always heard again: once, beside
a study, envsim's frames never reached it after the freeze while the
learner's progress did (the others had dropped it, and Fast DDS 2.9 does
not always mend that). The other services exit 3 to be started afresh; the
monitor keeps its pages connected.
"""
import asyncio
import json
import os
import re
import shutil
import signal
import struct
import subprocess
import sys
import time
import unittest
import urllib.error
import urllib.request

import websockets
import websockets.exceptions

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from live_run import LiveRun  # noqa: E402

BUILD, SOURCE = (os.path.abspath(a) for a in sys.argv[1:3])
LAUNCHER = os.path.join(SOURCE, "deploy", "run_local.py")
SUB = "foxglove.websocket.v1"
TOPICS = ["/fleet", "/users", "/metrics", "/health", "/learner"]
KILL_EPISODE, KILL_SLOT = 8, 60
EPISODES = 192


def frame(data):
    """Decodes a message data frame: (subscription id, timestamp ns, JSON)."""
    op, sub, ts = struct.unpack_from("<BIQ", data)
    assert op == 0x01, f"opcode {op}"
    return sub, ts, json.loads(data[13:].decode())


async def recv_json(ws, timeout=30):
    msg = await asyncio.wait_for(ws.recv(), timeout)
    assert isinstance(msg, str), "expected a text message"
    return json.loads(msg)


async def closed_after(ws, send, timeout=10):
    """Sends `send`, returns (status messages, close code) once the server closes."""
    await ws.send(send)
    statuses = []
    try:
        while True:
            msg = await asyncio.wait_for(ws.recv(), timeout)
            if isinstance(msg, str) and json.loads(msg).get("op") == "status":
                statuses.append(json.loads(msg))
    except websockets.exceptions.ConnectionClosed:
        pass
    return statuses, ws.close_code


class MonitorTest(unittest.TestCase):
    def test_protocol_fleet_failure_and_bad_clients(self):
        run_dir = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"tag_monitor_{os.getpid()}")
        self.addCleanup(shutil.rmtree, run_dir, True)  # after the checks
        run = LiveRun(LAUNCHER, BUILD, run_dir, EPISODES, "--checkpoint-every", "100",
                      "--kill-actor", f"2:{KILL_EPISODE}:{KILL_SLOT}")
        try:
            self.assertTrue(run.ready.wait(120) and run.url, "".join(run.lines))
            self.http_checks(run.url)
            asyncio.run(self.session(run.url.replace("http://", "ws://")))
        finally:
            run.wait()
        out = "".join(run.lines)
        self.assertEqual(run.proc.returncode, 0, out)
        self.assertIn("1 actor kill(s)", out)

    def test_a_frozen_monitor_serves_the_same_client_again(self):
        run_dir = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"tag_monitor_freeze_{os.getpid()}")
        self.addCleanup(shutil.rmtree, run_dir, True)  # after the checks
        # Twice the first run's length: its end (the monitor's with it) must
        # not fall in the seconds read after the freeze.
        run = LiveRun(LAUNCHER, BUILD, run_dir, 2 * EPISODES, "--checkpoint-every", "100")
        try:
            self.assertTrue(run.ready.wait(120) and run.url, "".join(run.lines))
            pid = int(subprocess.run(["pgrep", "-P", str(run.proc.pid), "-x", "monitor"],
                                     capture_output=True, text=True, check=True).stdout)
            before, after = asyncio.run(self.freeze_session(run.url.replace("http://", "ws://"), pid))
        finally:
            run.wait()
        self.assertEqual(run.proc.returncode, 0, "".join(run.lines))
        with open(os.path.join(run_dir, "logs", "monitor.log")) as f:
            log = f.read()
        # The SIGSTOP's freeze, and one rejoin for each freeze logged (a
        # starved moment on a loaded machine may add one of its own).
        freezes = re.findall(r"tag-monitor: this process was frozen for (\d+) ms, .*; it "
                             r"rejoins as a new participant", log)
        self.assertTrue(any(1500 <= int(ms) < 2000 for ms in freezes), log)
        rejoins = re.findall(r"monitor: rejoined DDS as a new participant \(rejoin (\d+)\)", log)
        self.assertEqual(rejoins, [str(n) for n in range(1, len(freezes) + 1)], log)
        with open(os.path.join(run_dir, "logs", "monitor.summary.json")) as f:
            self.assertEqual(json.load(f)["dds_rejoins"], len(freezes))
        for topic in ("/fleet", "/learner"):
            self.assertGreaterEqual(len(before[topic]), 2, f"{topic} before the freeze")
            self.assertGreaterEqual(len(after[topic]), 2, f"{topic} after the freeze: {len(after['/fleet'])} fleet, {len(after['/learner'])} progress; {log[-600:]}")
        # Fleet frames of episodes after any seen before the freeze, and the
        # learner's progress past it.
        self.assertGreater(min(f["episode"] for f in after["/fleet"]),
                           max(f["episode"] for f in before["/fleet"]))
        self.assertGreater(min(p["episodes_done"] for p in after["/learner"]),
                           max(p["episodes_done"] for p in before["/learner"]))

    async def freeze_session(self, uri, pid):
        """({topic: messages} before the freeze, the same from 2 s after it ended)."""
        ws = await websockets.connect(uri, subprotocols=[SUB], max_size=None)
        await recv_json(ws)
        adv = await recv_json(ws)
        ids = {c["topic"]: c["id"] for c in adv["channels"]}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": 7, "channelId": ids["/fleet"]}, {"id": 8, "channelId": ids["/learner"]}]}))
        topic_of = {7: "/fleet", 8: "/learner"}

        async def read_until(enough, seconds):
            got = {"/fleet": [], "/learner": []}
            end = time.monotonic() + seconds
            while not enough(got) and time.monotonic() < end:
                try:
                    sub, _, body = frame(await asyncio.wait_for(ws.recv(), end - time.monotonic()))
                except asyncio.TimeoutError:
                    break
                got[topic_of[sub]].append(body)
            return got

        # Positive control: both topics flow before the freeze.
        before = await read_until(lambda g: len(g["/fleet"]) >= 3 and len(g["/learner"]) >= 2, 30)
        os.kill(pid, signal.SIGSTOP)
        time.sleep(1.5)  # the process, not this client, is frozen: a blocking sleep is what we want
        os.kill(pid, signal.SIGCONT)
        await read_until(lambda g: False, 2.0)  # what was queued while frozen arrives first
        after = await read_until(lambda g: len(g["/fleet"]) >= 3 and len(g["/learner"]) >= 2, 10)
        await ws.close()
        return before, after

    def http_checks(self, url):
        page = urllib.request.urlopen(url, timeout=10).read().decode()
        self.assertIn("TAG-MAPPO fleet monitor", page)
        js = urllib.request.urlopen(url + "monitor.js", timeout=10)
        self.assertEqual(js.headers["Content-Type"], "text/javascript; charset=utf-8")
        with self.assertRaises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(url + "nope", timeout=10)
        self.assertEqual(e.exception.code, 404)
        with self.assertRaises(urllib.error.HTTPError) as e:
            urllib.request.urlopen(urllib.request.Request(url + "fault/kill/1", method="POST"),
                                   timeout=10)
        self.assertEqual(e.exception.code, 403)

    async def session(self, uri):
        with self.assertRaises(websockets.exceptions.InvalidStatusCode) as e:
            await websockets.connect(uri)
        self.assertEqual(e.exception.status_code, 400)

        ws = await websockets.connect(uri, subprotocols=[SUB], max_size=None)
        self.assertEqual(ws.subprotocol, SUB)
        info = await recv_json(ws)
        self.assertEqual(info["op"], "serverInfo")
        self.assertEqual(info["capabilities"], [])
        self.assertEqual(info["metadata"]["allow_faults"], "false")
        adv = await recv_json(ws)
        self.assertEqual(adv["op"], "advertise")
        self.assertEqual([c["topic"] for c in adv["channels"]], TOPICS)
        for c in adv["channels"]:
            self.assertEqual((c["encoding"], c["schemaEncoding"]), ("json", "jsonschema"))
            self.assertEqual(json.loads(c["schema"])["type"], "object")
        ids = {c["topic"]: c["id"] for c in adv["channels"]}
        sub_of = {t: 100 + i for i, t in enumerate(TOPICS)}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": sub_of[t], "channelId": ids[t]} for t in TOPICS]}))
        topic_of = {v: k for k, v in sub_of.items()}

        got = {t: [] for t in TOPICS}
        last_ts = {t: 0 for t in TOPICS}

        async def read_all():  # the good client, until the run ends
            try:
                while True:
                    msg = await asyncio.wait_for(ws.recv(), 60)
                    self.assertIsInstance(msg, bytes, f"unexpected text message {msg}")
                    sub, ts, body = frame(msg)
                    self.assertIn(sub, topic_of)
                    self.assertGreaterEqual(ts, last_ts[topic_of[sub]])  # per channel
                    last_ts[topic_of[sub]] = ts
                    got[topic_of[sub]].append(body)
            except websockets.exceptions.ConnectionClosed:
                pass  # the run ended and the monitor with it
        reader = asyncio.create_task(read_all())
        while len(got["/fleet"]) < 3 and not reader.done():
            await asyncio.sleep(0.05)
        self.assertGreaterEqual(len(got["/fleet"]), 3, "fewer than 3 fleet frames")
        before, after = await self.bad_clients(uri, ids, got)
        self.assertGreater(after, before, "the good client got no frame in the unsubscribed one's window")
        await reader
        self.check_fleet(got)

    async def bad_clients(self, uri, ids, got):
        """Bad clients closed; an unsubscribed one gets nothing while the good
        client (whose count `got` grows meanwhile) does."""
        for payload, code, why in (("not json", 1008, "not a JSON object"),
                                   (b"\x01\x00\x00\x00\x00", 1008, "binary client messages"),
                                   ("x" * 70000, 1009, None)):
            bad = await websockets.connect(uri, subprotocols=[SUB], max_size=None)
            await recv_json(bad)
            await recv_json(bad)
            statuses, close_code = await closed_after(bad, payload)
            self.assertEqual(close_code, code, payload[:20])
            if why:
                self.assertEqual(len(statuses), 1, statuses)
                self.assertEqual(statuses[0]["level"], 2)
                self.assertIn(why, statuses[0]["message"])
        quiet = await websockets.connect(uri, subprotocols=[SUB], max_size=None)
        await recv_json(quiet)
        await recv_json(quiet)
        await quiet.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": ids["/metrics"]}]}))
        first = await asyncio.wait_for(quiet.recv(), 30)  # positive control: it is subscribed
        self.assertEqual(frame(first)[0], 1)
        await quiet.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [1]}))
        await asyncio.sleep(0.3)  # frames already on the wire
        drained = 0
        try:
            while True:
                await asyncio.wait_for(quiet.recv(), 0.01)
                drained += 1
        except asyncio.TimeoutError:
            pass
        good_before = len(got["/fleet"])
        with self.assertRaises(asyncio.TimeoutError):
            await asyncio.wait_for(quiet.recv(), 1.5)
        good_after = len(got["/fleet"])
        await quiet.close()
        return good_before, good_after

    def check_fleet(self, got):
        fleet, users, health = got["/fleet"], got["/users"], got["/health"]
        # The monitor forwards each episode's last slot whatever its rate:
        # env 0 of every iteration after the kill (bases 12, 16, ..., EPISODES - 4;
        # EPISODES episodes of 4 environments, 100 slots) is here at slot 99.
        last = {f["episode"] for f in fleet if f["slot"] == 99}
        self.assertEqual(set(range(12, EPISODES, 4)) - last, set())
        users_at = {(u["episode"], u["slot"]): u for u in users}
        # Down from the kill to the end of its iteration (episodes 8-11, 4
        # environments); the launcher starts the actor again as the next begins.
        after_kill = lambda f: f["episode"] // 4 == KILL_EPISODE // 4 and f["slot"] >= KILL_SLOT
        n_before = n_after = 0
        for f in fleet:
            self.assertEqual(len(f["nodes"]), 5)
            gbs = f["nodes"][0]
            self.assertEqual((gbs["kind"], gbs["x_m"], gbs["y_m"], gbs["z_m"]), ("gbs", 500, 500, 25))
            self.assertEqual([n["uav"] for n in f["nodes"][1:]], [0, 1, 2, 3])
            self.assertEqual(sum(n["serving_users"] for n in f["nodes"]), 140)
            alive2 = f["nodes"][3]["alive"]
            if after_kill(f):
                self.assertFalse(alive2, (f["episode"], f["slot"]))
                self.assertEqual(f["nodes"][3]["serving_users"], 0)
                self.assertEqual(f["alive_uavs"], 3)
                n_after += 1
            else:
                self.assertTrue(alive2, (f["episode"], f["slot"]))
                self.assertEqual(f["alive_uavs"], 4)
                n_before += 1
            u = users_at.get((f["episode"], f["slot"]))
            if u:
                self.assertEqual(len(u["x_m"]), 140)
                self.assertTrue(all(0 <= x <= 1000 for x in u["x_m"] + u["y_m"]))
                counts = [u["node"].count(i) for i in range(5)]
                self.assertEqual(counts, [n["serving_users"] for n in f["nodes"]])
        self.assertGreater(n_before, 0)
        self.assertGreater(n_after, 0)
        late = [h for h in health if h["episode"] // 4 == KILL_EPISODE // 4 and h["slot"] > KILL_SLOT]
        self.assertTrue(late)
        self.assertTrue(all(not h["actors"][2]["present"] for h in late))
        self.assertTrue(all(h["actors"][0]["present"] for h in late))
        back = [h for h in health if h["episode"] >= KILL_EPISODE // 4 * 4 + 4]
        self.assertTrue(back)
        self.assertTrue(all(h["actors"][2]["present"] for h in back))
        progress = got["/learner"]
        self.assertTrue(progress)
        self.assertEqual(progress[-1]["episodes_total"], EPISODES)
        self.assertEqual(progress[-1]["episodes_done"], EPISODES)
        self.assertEqual(progress[-1]["method"], "tag-mappo")


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1])
