# ParaView reads drumlab's particle snapshots with its default reader (Xdmf3ReaderS, XDMF 3 file
# snapshots.xdmf) and with its legacy "XDMF Reader" (XDMF 2 file snapshots_xdmf2.xmf), and both
# give the same particles at every time. Run by ctest through pvbatch when ParaView is installed:
#   pvbatch paraview_snapshots.py DRUMLAB CONFIG WORKDIR
import os
import shutil
import subprocess
import sys

from paraview import servermanager
from paraview.simple import XDMFReader, Xdmf3ReaderS

drumlab, config, work = sys.argv[1], sys.argv[2], sys.argv[3]
out = os.path.join(work, "paraview_snapshots")
shutil.rmtree(out, ignore_errors=True)
subprocess.run([drumlab, "--quiet", "simulate", config, "--out", out, "--set", "particles.count=40",
                "--set", "run.settle_max_s=0.05", "--set", "thermal.enabled=false", "--set", "run.duration_s=0.04",
                "--set", "output.snapshot_interval_s=0.01", "--set", "run.threads=1"], check=True)


def particles(reader, time):
    reader.UpdatePipeline(time)
    data = servermanager.Fetch(reader)
    block = data.GetBlock(0) if data.IsA("vtkMultiBlockDataSet") else data
    points = block.GetPoints()
    velocity = block.GetPointData().GetArray("velocity")
    assert points is not None and velocity is not None, "no points or no velocity"
    return ([points.GetPoint(i) for i in range(points.GetNumberOfPoints())],
            [velocity.GetTuple3(i) for i in range(velocity.GetNumberOfTuples())])


default = Xdmf3ReaderS(FileName=[os.path.join(out, "snapshots.xdmf")])
legacy = XDMFReader(FileNames=[os.path.join(out, "snapshots_xdmf2.xmf")])
times = list(default.TimestepValues)
assert len(times) == 4, f"expected 4 snapshot times, got {times}"
assert times == list(legacy.TimestepValues), (times, list(legacy.TimestepValues))
for t in times:
    a, b = particles(default, t), particles(legacy, t)
    assert len(a[0]) == 40, f"t = {t}: the default reader shows {len(a[0])} particles, expected 40"
    assert a == b, f"t = {t}: the two readers disagree"
first, last = particles(default, times[0]), particles(default, times[-1])
assert first[0] != last[0], "the particles did not move between the first and the last snapshot"
print(f"ParaView read {len(times)} snapshots of 40 particles with both readers, identical")
