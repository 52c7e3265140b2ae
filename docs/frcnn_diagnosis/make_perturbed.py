# 3 copies of each case with 6 % of the boxes dropped at random (seeded):
# /tmp/frc/pert/c{1,2}_{fairmot,frcnn}_s{1,2,3}.toml, used by runp.sh.
import random, subprocess, os
os.makedirs('/tmp/frc/pert', exist_ok=True)
for seq in ['1', '2']:
    for det in ['fairmot', 'frcnn']:
        for seed in [1, 2, 3]:
            random.seed(seed * 100 + int(seq))
            for c in range(1, 5):
                with open(f'/tmp/frc/pert/c{seq}_{det}_s{seed}_{c}.txt', 'w') as o:
                    for l in open(f'../shared/data/cmc/CMC{seq}/det_{det}/Cam_{c}.txt'):
                        if random.random() > 0.06: o.write(l)
            subprocess.run(f"sed -e 's#../shared/data/cmc/CMC{seq}/det_{det}/Cam_\\([1-4]\\).txt#/tmp/frc/pert/c{seq}_{det}_s{seed}_\\1.txt#' /tmp/frc/cmc{seq}_{det}.toml > /tmp/frc/pert/c{seq}_{det}_s{seed}.toml", shell=True)
