#!/usr/bin/python3
"""Summarises a RenderDoc capture (.rdc) as JSON: every debug-label region
(vkCmdBeginDebugUtilsLabelEXT ... vkCmdEndDebugUtilsLabelEXT) with the number of draw
calls it holds, counted recursively, and totals for the whole capture.

Usage: /usr/bin/python3 tools/inspect_capture.py FILE.rdc

Needs RenderDoc's Python module (Debian/Ubuntu: apt-get install python3-renderdoc), which
is built for the system interpreter: run it with /usr/bin/python3, not a pyenv/venv python.
The capture is opened for local replay (so it needs a Vulkan driver, lavapipe will do),
but nothing is replayed beyond what listing the actions needs.

Output (stdout):
  {"capture": PATH, "driver": "Vulkan",
   "labels": [{"name": "caustic map", "path": ["caustic map"], "depth": 0,
               "event_id": 34, "draws": 6, "dispatches": 0}, ...],
   "totals": {"labels": N, "draws": N, "dispatches": N, "actions": N,
              "draws_outside_labels": N}}
Labels are listed in capture order, each after the label that contains it; "path" is the
chain of enclosing label names, ending with its own. Errors go to stderr, exit status 1.
"""

import json
import sys

try:
    import renderdoc as rd
except ImportError as e:
    sys.stderr.write(
        "error: RenderDoc's Python module is missing (Debian/Ubuntu: apt-get install "
        "python3-renderdoc; run with /usr/bin/python3): %s\n" % e
    )
    sys.exit(1)


class CaptureError(Exception):
    pass


def is_label(action):
    """A debug-label region: a pushed marker (not one RenderDoc made up) with children."""
    return (
        bool(action.flags & rd.ActionFlags.PushMarker)
        and not action.IsFakeMarker()
        and len(action.children) > 0
    )


def summarise(controller):
    structured = controller.GetStructuredFile()
    labels = []
    totals = {"labels": 0, "draws": 0, "dispatches": 0, "actions": 0, "draws_outside_labels": 0}

    def walk(action, path):
        """Visits `action` and its children; returns its (draws, dispatches), recursively."""
        totals["actions"] += 1
        draws = 1 if action.flags & rd.ActionFlags.Drawcall else 0
        dispatches = 1 if action.flags & rd.ActionFlags.Dispatch else 0
        totals["draws"] += draws
        totals["dispatches"] += dispatches
        if draws and not path:
            totals["draws_outside_labels"] += 1
        entry = None
        child_path = path
        if is_label(action):
            name = action.GetName(structured)
            child_path = path + [name]
            entry = {
                "name": name,
                "path": child_path,
                "depth": len(path),
                "event_id": action.eventId,
                "draws": 0,
                "dispatches": 0,
            }
            labels.append(entry)
            totals["labels"] += 1
        for child in action.children:
            d, x = walk(child, child_path)
            draws += d
            dispatches += x
        if entry is not None:
            entry["draws"] = draws
            entry["dispatches"] = dispatches
        return draws, dispatches

    for root in controller.GetRootActions():
        walk(root, [])
    return labels, totals


def inspect(path):
    capture = rd.OpenCaptureFile()
    try:
        result = capture.OpenFile(path, "", None)
        if not result.OK():
            raise CaptureError("cannot open %s: %s" % (path, result.Message()))
        if capture.LocalReplaySupport() != rd.ReplaySupport.Supported:
            raise CaptureError(
                "%s (%s) cannot be replayed on this machine" % (path, capture.DriverName())
            )
        result, controller = capture.OpenCapture(rd.ReplayOptions(), None)
        if not result.OK():
            raise CaptureError("cannot replay %s: %s" % (path, result.Message()))
        try:
            labels, totals = summarise(controller)
        finally:
            controller.Shutdown()
        return {
            "capture": path,
            "driver": capture.DriverName(),
            "labels": labels,
            "totals": totals,
        }
    finally:
        capture.Shutdown()


def main(argv):
    if len(argv) != 2 or argv[1].startswith("-"):
        sys.stderr.write("usage: /usr/bin/python3 tools/inspect_capture.py FILE.rdc\n")
        return 2
    rd.InitialiseReplay(rd.GlobalEnvironment(), [])
    try:
        summary = inspect(argv[1])
    except CaptureError as e:
        sys.stderr.write("error: %s\n" % e)
        return 1
    finally:
        rd.ShutdownReplay()
    json.dump(summary, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
