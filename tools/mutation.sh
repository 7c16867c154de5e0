#!/usr/bin/env bash
# Mutation testing of alloc's science modules with mutmut (3.x), one module group at a time.
#
#   tools/mutation.sh GROUP [MUTANT_PATTERN ...]     e.g.  tools/mutation.sh geometry
#   MUTATION_RAY_KERNEL=auto MUTATION_TESTS="tests/geometry/test_ray_batch.py tests/design/test_cost.py" \
#       tools/mutation.sh design 'alloc.geometry.ray_batch.*compiled*'      (the compiled design cost)
#
# GROUP is one of: geometry, rays, lp, controllability, allocation, design, design_set, failures,
# uncertainty, aircraft (see the case table below: which files are mutated and which
# fast tests judge them).  MUTANT_PATTERNs (fnmatch, as mutmut takes them, e.g.
# 'alloc.geometry.zonotope.x_zonotope_facets*') restrict the run to those mutants.
# Needs `pip install mutmut` (3.x; not a dependency of alloc, not run in CI: it is slow).
# Environment: MUTATION_DIR (default /tmp/alloc-mutation), MUTMUT (the mutmut
# executable), MUTMUT_CHILDREN (parallel mutants, default 2), ALLOC_REPO (the
# checkout to copy, default this one), MUTATION_TESTS (a space-separated test selection
# replacing the group's).
#
# The repository is never touched: the sources, tests, data and pyproject.toml are
# copied to WORKDIR = $MUTATION_DIR/GROUP, a setup.cfg with a
# [mutmut] section is written there (mutmut reads setup.cfg when pyproject.toml has
# no [tool.mutmut]), and mutmut runs in that copy.  Results stay in WORKDIR/mutants
# and a re-run continues where the last one stopped; inspect survivors with
#   cd WORKDIR && mutmut results          # one line per surviving mutant
#   cd WORKDIR && mutmut show NAME        # its diff
# The numpy ray kernel is forced (ALLOC_RAY_KERNEL=numpy): mutmut's trampolines
# cannot run inside numba-compiled code, so alloc/geometry/_numba_ray.py is not
# mutated and the [numba] test parameters are deselected; so are the tests of the
# command line (-k "not command") and the executor-equality sweep (a Dask cluster per mutant), which
# are slow and judge no science.
set -euo pipefail

group=${1:?usage: tools/mutation.sh GROUP [MUTANT_PATTERN ...]}
shift
repo=${ALLOC_REPO:-$(cd "$(dirname "$0")/.." && pwd)}
work=${MUTATION_DIR:-/tmp/alloc-mutation}/$group
mutmut=${MUTMUT:-mutmut}
children=${MUTMUT_CHILDREN:-2}

case $group in
  geometry)
    mutate="alloc/geometry/zonotope.py alloc/geometry/ams.py alloc/geometry/hull.py alloc/geometry/triangles.py alloc/geometry/triangulation.py alloc/geometry/kernels.py"
    tests="tests/geometry/test_ams.py tests/geometry/test_kernels.py tests/geometry/test_triangles_paper.py tests/geometry/test_triangles.py tests/geometry/test_triangulation.py tests/geometry/test_zonotope_construction.py tests/geometry/test_kernel_backend.py" ;;
  rays)
    mutate="alloc/rays/geometric.py alloc/rays/solve.py"
    tests="tests/rays/test_rays.py tests/rays/test_geometric.py" ;;
  lp)
    mutate="alloc/rays/lp/_problem.py alloc/rays/lp/_scaled_lp.py alloc/rays/lp/_proof.py alloc/rays/lp/_backend.py alloc/rays/lp/_packages.py"
    tests="tests/rays/test_lp_backends.py tests/rays/test_lp_problem.py tests/rays/test_lp_packages.py" ;;
  controllability)
    mutate="alloc/controllability/margins.py alloc/controllability/disturbance.py alloc/controllability/directions.py alloc/controllability/rms.py alloc/controllability/containment.py alloc/controllability/worst_direction.py alloc/controllability/studies.py alloc/controllability/sections.py"
    tests="tests/controllability/test_margins.py tests/controllability/test_disturbance.py tests/controllability/test_directions.py tests/controllability/test_rms.py tests/controllability/test_containment.py tests/controllability/test_worst_direction.py tests/controllability/test_studies.py tests/controllability/test_sections.py" ;;
  allocation)
    mutate="alloc/allocation/direct.py alloc/allocation/pseudo.py alloc/allocation/wls.py alloc/allocation/_core.py alloc/allocation/acai.py"
    tests="tests/allocation/test_allocation.py tests/allocation/test_allocators.py tests/allocation/test_allocators_reference.py tests/allocation/test_wls.py tests/allocation/test_pseudo_inverse.py tests/allocation/test_core.py tests/allocation/test_acai.py" ;;
  design)
    mutate="alloc/design/parameters.py alloc/design/point.py alloc/design/cost.py alloc/design/problem.py alloc/design/search.py alloc/design/study.py alloc/design/sections.py alloc/geometry/ray_batch.py"
    tests="tests/design/test_problem.py tests/design/test_options.py tests/design/test_cost.py tests/geometry/test_ray_batch.py tests/design/test_paper_comparison.py tests/design/test_study.py tests/design/test_search.py tests/design/test_point.py" ;;
  design_set)
    mutate="alloc/design/requirement_set.py"
    tests="tests/design/test_paper_comparison.py tests/design/test_options.py tests/design/test_requirement_set.py" ;;
  failures)
    mutate="alloc/controllability/failures.py"
    tests="tests/controllability/test_failures.py" ;;
  uncertainty)
    mutate="alloc/controllability/uncertainty.py"
    tests="tests/controllability/test_uncertainty_effects.py tests/controllability/test_uncertainty.py" ;;
  aircraft)
    mutate="alloc/aircraft/trim.py alloc/aircraft/rotors.py alloc/aircraft/channels.py alloc/aircraft/frames.py"
    tests="tests/aircraft/test_aircraft.py tests/controllability/test_disturbance.py tests/aircraft/test_frames_and_channels.py tests/aircraft/test_rotors_by_hand.py tests/aircraft/test_trim_closed_forms.py" ;;
  *) echo "tools/mutation.sh: unknown group '$group'" >&2; exit 2 ;;
esac
# MUTATION_TESTS replaces the test selection, e.g. to re-check earlier survivors against new tests only
# (a survivor already survived the rest of the selection).
tests=${MUTATION_TESTS:-$tests}

mkdir -p "$work"
# a fresh copy of the code and tests (mutmut's own results in $work/mutants are kept, so a re-run resumes)
for item in alloc tests data pyproject.toml README.md docs; do
  rm -rf "${work:?}/$item"
  cp -r "$repo/$item" "$work/$item"
done
existing_tests=""
for t in $tests; do [ -e "$repo/$t" ] && existing_tests="$existing_tests $t"; done
{
  echo "[mutmut]"
  echo "source_paths = alloc"
  echo "also_copy ="
  echo "    data"
  echo "    README.md"
  echo "    docs"
  echo "only_mutate ="
  for f in $mutate; do echo "    $f"; done
  echo "do_not_mutate = alloc/geometry/_numba_ray.py"
  echo "pytest_add_cli_args_test_selection ="
  for t in $existing_tests; do echo "    $t"; done
  echo "pytest_add_cli_args ="
  echo "    -p"
  echo "    no:cacheprovider"
  echo "    -k"
  echo "    not numba and not command and not sweeps_are_identical"
} > "$work/setup.cfg"

cd "$work"
# MUTATION_RAY_KERNEL=auto keeps the compiled kernels (for groups whose code calls them, e.g. design's
# compiled cost; _numba_ray.py itself is never mutated): the default numpy runs the reference paths only.
export ALLOC_RAY_KERNEL=${MUTATION_RAY_KERNEL:-numpy} PYTHONDONTWRITEBYTECODE=1
start=$(date +%s)
nice -n 10 "$mutmut" run --max-children "$children" "$@" || true
echo "mutmut run for $group: $(( $(date +%s) - start )) s"
"$mutmut" export-cicd-stats >/dev/null 2>&1 || true
[ -f mutants/mutmut-cicd-stats.json ] && cat mutants/mutmut-cicd-stats.json && echo
echo "survivors (mutmut results):"
"$mutmut" results
