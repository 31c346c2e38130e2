import sys, time, dataclasses
sys.path.insert(0, '/work/main/scripts')
from swarm_cli import headless
from swarm_world.core.scenario import load_scenario, Sensing
import numpy as np
args = dict(a.split('=') for a in sys.argv[1:])
sc = load_scenario(f"/work/main/ros2_ws/scenarios/{args.get('scenario','flat')}.yaml").with_overrides(robots=int(args.get('n', 30)))
if 'noise' in args:
    sc = sc.with_overrides(sensing=Sensing(sc.sensing.radius, float(args['noise']), float(args.get('bnoise', 0.02))))
if 'seed' in args: sc = sc.with_overrides(seed=int(args['seed']))
over = {k[2:]: (float(v) if v.replace('.','').isdigit() else (v == 'true' if v in ('true','false') else v)) for k, v in args.items() if k.startswith('r.')}
st = headless.run(sc, int(args.get('steps', 600)), over, report_every=int(args.get('every', 100)))
np.save(args.get('out', '/tmp/h2_poses.npy'), st.poses)
from collections import Counter
print(Counter(r.mode for r in st.last_results))
