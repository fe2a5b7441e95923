#!/usr/bin/python3
"""An include against the stage order fails to compile (docs/architecture.md).

For each stage, the compile command of one of its sources (from compile_commands.json) is run on
a small file that includes a header of a stage it may see (must compile) and, separately, one of
a stage after it in the order (must fail with "No such file"). Usage: stage_order_test.py BUILD_DIR
"""
import json
import os
import shlex
import subprocess
import sys
import tempfile

# stage -> (a source of it, a header it may include, a header it must not see)
CASES = {
    "geometry": ("geometry/types.cpp", "geometry/voxel_map.h", "raycast/map_scene.h"),
    "recon": ("recon/triangulation.cpp", "geometry/types.h", "raycast/map_scene.h"),
    "raycast": ("raycast/renderer.cpp", "geometry/mesh.h", "planning/planner.h"),
    "planning": ("planning/planner.cpp", "raycast/nbv_cost.h", "mission/mission.h"),
    "mission": ("mission/mission.cpp", "recon/pair_reconstruction.h", "experiment/experiment.h"),
    "experiment": ("experiment/run.cpp", "mission/mission.h", "server/session.h"),
    "server": ("server/session.cpp", "io/json_io.h", "experiment/experiment.h"),
}


def compiles(command, directory, header):
    with tempfile.TemporaryDirectory() as tmp:
        source = os.path.join(tmp, "probe.cpp")
        with open(source, "w") as f:
            f.write(f'#include "{header}"\nint main() {{ return 0; }}\n')
        args = shlex.split(command)
        # Replace the source and the object of the original command; compile only.
        out = args.index("-o")
        args[out + 1] = os.path.join(tmp, "probe.o")
        src = args.index("-c")
        args[src + 1] = source
        run = subprocess.run(args, cwd=directory, capture_output=True, text=True)
        return run.returncode == 0, run.stderr


def main():
    build = sys.argv[1]
    with open(os.path.join(build, "compile_commands.json")) as f:
        commands = {os.path.relpath(e["file"], os.path.dirname(os.path.abspath(__file__)) + "/../.."): e
                    for e in json.load(f)}
    failures = 0
    for stage, (source, allowed, forbidden) in CASES.items():
        entry = commands[source]
        command = entry["command"].replace("ccache ", "", 1) if entry["command"].startswith("ccache ") else entry["command"]
        ok, err = compiles(command, entry["directory"], allowed)
        if not ok:
            print(f"FAIL {stage}: {allowed} does not compile:\n{err[-800:]}")
            failures += 1
        ok, err = compiles(command, entry["directory"], forbidden)
        if ok or "No such file" not in err:
            print(f"FAIL {stage}: {forbidden} (against the order) {'compiled' if ok else 'failed for another reason'}")
            failures += 1
        else:
            print(f"ok   {stage}: sees {allowed.split('/')[0]}, not {forbidden.split('/')[0]}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
