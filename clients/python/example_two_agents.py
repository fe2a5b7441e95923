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
        images = [render(args.scenic, scratch, "start0", agents[0]), render(args.scenic, scratch, "start1", agents[1])]
        pairs = [((0, agents[0], images[0]), (1, agents[1], images[1]))]  # both agents' starting views
        for iteration in range(args.iterations):
            kept = 0
            for a, b in pairs:  # (agent, pose, image) of the left and right view
                observed = client.call("observe_images", agents=[a[0], b[0]] if a[0] != b[0] else [a[0]],
                                       left={"pose": a[1], "image": a[2]}, right={"pose": b[1], "image": b[2]})
                kept += observed["reconstruction"]["kept"]
            goals = [client.call("goal", agent=i) for i in range(2)]
            plan = client.call("plan_joint", time_budget=4)
            new_poses = plan["next_poses"]
            new_images = [render(args.scenic, scratch, f"v{iteration}_{i}", new_poses[i]) for i in range(2)]
            if plan["mode"] == "collaborative":
                # The mover's new view pairs with its partner's (static) view: collaborative stereo.
                m, p = plan["mover"], plan["partner"]
                pairs = [((m, new_poses[m], new_images[m]), (p, agents[p], images[p]))]
            else:
                # Each agent pairs its previous view with its new one (structure from motion).
                pairs = [((i, agents[i], images[i]), (i, new_poses[i], new_images[i])) for i in range(2)
                         if new_poses[i] != agents[i]]
            agents, images = new_poses, new_images
            stats = client.call("map_stats")
            print(f"iteration {iteration + 1}: {kept} points from the last pairs, goal costs "
                  f"{goals[0]['cost']:.3f} / {goals[1]['cost']:.3f}, next: {plan['mode']}, "
                  f"map {stats['occupied']} occupied voxels, {stats['points']} points")


if __name__ == "__main__":
    main()
