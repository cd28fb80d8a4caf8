#!/bin/bash
# A sweep on a Slurm cluster: 4 nodes × 32 ranks, one case at a time per
# rank, handed out by rank 0. DIR must be on a file system every node sees.
# A job that runs out of time (or loses a node) is finished by submitting
# the same script again: complete cases are kept.
#SBATCH --job-name=mrsusp-sweep
#SBATCH --nodes=4
#SBATCH --ntasks-per-node=32
#SBATCH --cpus-per-task=1
#SBATCH --time=02:00:00
#SBATCH --output=sweep-%j.log
set -eu
srun --mpi=pmix mrsusp sweep examples/sweep/seeds.cfg -o "$HOME/studies/seeds"
# Hybrid instead: one rank per node with a worker thread per core:
#   #SBATCH --ntasks-per-node=1 --cpus-per-task=32
#   srun --mpi=pmix mrsusp sweep study.cfg -o DIR --jobs "$SLURM_CPUS_PER_TASK"
