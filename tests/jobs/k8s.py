#!/usr/bin/env python3
"""The Kubernetes recipe without a cluster: recipes/k8s-render.yaml is read as YAML and
checked (an Indexed Job whose completions match its --shard k8s/N, a merge Job after it),
then each pod's command is run here with JOB_COMPLETION_INDEX set and /data a temporary
folder, then the merge's; the image must equal the whole render's.

    python3 tests/jobs/k8s.py TURBORAY SCENE.ray
"""
import os
import shutil
import subprocess
import sys
import tempfile

import yaml


def main():
    binary, scene = os.path.abspath(sys.argv[1]), os.path.abspath(sys.argv[2])
    here = os.path.dirname(os.path.abspath(__file__))
    docs = list(yaml.safe_load_all(open(os.path.join(here, "../../recipes/k8s-render.yaml"))))
    render, merge = docs
    assert render["kind"] == "Job" and merge["kind"] == "Job"
    spec = render["spec"]
    assert spec["completionMode"] == "Indexed"
    command = spec["template"]["spec"]["containers"][0]["command"]
    n = int(command[command.index("--shard") + 1].split("/")[1])
    assert spec["completions"] == n, "completions must match --shard k8s/N"
    merge_command = merge["spec"]["template"]["spec"]["containers"][0]["command"]
    data = tempfile.mkdtemp(prefix="turboray-k8s-")
    try:
        shutil.copy(scene, os.path.join(data, "scene.ray"))
        for name in os.listdir(os.path.dirname(scene)):
            if name.endswith(".obj"):
                shutil.copy(os.path.join(os.path.dirname(scene), name), data)
        bindir = os.path.join(data, "bin")
        os.mkdir(bindir)
        os.symlink(binary, os.path.join(bindir, "turboray"))
        env = dict(os.environ, PATH=bindir + os.pathsep + os.environ["PATH"])
        local = lambda args: [a.replace("/data", data) for a in args]
        for index in range(n):
            subprocess.run(local(command), check=True, env=dict(env, JOB_COMPLETION_INDEX=str(index)))
        subprocess.run(local(merge_command), check=True, env=env)
        whole = os.path.join(data, "whole.png")
        subprocess.run([binary, "render", os.path.join(data, "scene.ray"), "-o", whole, "--quiet"], check=True)
        if open(whole, "rb").read() != open(os.path.join(data, "image.png"), "rb").read():
            raise SystemExit("k8s: the merged image differs from the whole render")
        print(f"k8s: {n} indexed pods merged to the whole render's image")
    finally:
        shutil.rmtree(data)


if __name__ == "__main__":
    main()
