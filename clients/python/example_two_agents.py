#!/usr/bin/python3
"""Two simulated agents driven through ten observe -> plan_joint iterations against a running
`scenic serve`, with images rendered by `scenic render` of the built-in room.

usage: example_two_agents.py [--port 7878] [--scenic build/bin/scenic] [--token SECRET]

Each iteration renders both agents' views, sends them as an image pair (observe_images, PNG as
base64), asks each agent for its goal, then asks for a joint plan and moves the agents to the
plan's next poses.
"""
import argparse
import json
import os
import subprocess
import tempfile

from scenic_client import ScenicClient, png_base64, pose

CAMERA = {"fx": 277.1, "fy": 277.1, "cx": 159.5, "cy": 119.5, "width": 320, "height": 240, "near": 0.1, "far": 8.0}


def render(scenic, directory, name, view):
    camera_path = os.path.join(directory, "camera.json")
    pose_path = os.path.join(directory, name + ".json")
    image_path = os.path.join(directory, name + ".png")
    with open(camera_path, "w") as f:
        json.dump(CAMERA, f)
    with open(pose_path, "w") as f:
        json.dump(view, f)
    subprocess.run([scenic, "render", "--camera", camera_path, "--pose", pose_path, "--out", image_path],
                   check=True, capture_output=True)
    return png_base64(image_path)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=7878)
    parser.add_argument("--token")
    parser.add_argument("--scenic", default=os.path.join(os.path.dirname(__file__), "..", "..", "build", "bin", "scenic"))
    parser.add_argument("--iterations", type=int, default=10)
    args = parser.parse_args()
    looking_along_x = [0.5, -0.5, 0.5, -0.5]  # camera +Z along world +x
    agents = [pose([2.0, 2.3, 1.3], looking_along_x), pose([2.0, 2.6, 1.3], looking_along_x)]
    with ScenicClient(args.host, args.port, token=args.token) as client, tempfile.TemporaryDirectory() as scratch:
        client.call("configure", camera=CAMERA, agents=agents, particles=500, seed=1)
        for iteration in range(args.iterations):
            left = render(args.scenic, scratch, f"a{iteration}", agents[0])
            right = render(args.scenic, scratch, f"b{iteration}", agents[1])
            observed = client.call("observe_images", agents=[0, 1], left={"pose": agents[0], "image": left},
                                   right={"pose": agents[1], "image": right})
            goals = [client.call("goal", agent=i) for i in range(2)]
            plan = client.call("plan_joint", time_budget=4)
            agents = plan["next_poses"]
            stats = client.call("map_stats")
            print(f"iteration {iteration + 1}: {observed['reconstruction']['kept']} points from the pair, "
                  f"goal costs {goals[0]['cost']:.3f} / {goals[1]['cost']:.3f}, mode {plan['mode']}, "
                  f"map {stats['occupied']} occupied voxels, {stats['points']} points")


if __name__ == "__main__":
    main()
