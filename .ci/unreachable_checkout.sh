#!/usr/bin/env bash
# .ci/unreachable_checkout.sh: the tests that run plan as another user (as root, `setpriv` to
# nobody) must test what they mean wherever the checkout is, including inside a 0700 directory
# that nobody cannot enter (root's home on Debian, any `mktemp -d`): issue 25. As root this
# clones HEAD into a fresh `mktemp -d` (0700, root's) and runs exactly those tests there; each
# must pass, none may print `skipped:`. Not root: prints `skipped: .ci/unreachable_checkout.sh
# (reason)` and exits 0 (setpriv cannot switch users, so those tests take their own-user branch).
#
#   bash .ci/unreachable_checkout.sh
#
# Cheap: the clone's target directory is seeded with hard links to this checkout's built
# dependencies (never plan's own units), so only plan and the test crate compile. Sharing
# this checkout's target directory instead (CARGO_TARGET_DIR) would not do: cargo gives the
# clone's units the same names and judges freshness by mtime, so this checkout's test binaries
# would be left pointing at the (removed) clone.
#
# AS_NOBODY lists every test that calls OtherUser::new (tests/suite/repository.rs checks the list
# against tests/, so a new such test cannot be left out).
set -euo pipefail
cd "$(dirname "$0")/.."

AS_NOBODY="
cli::out_in_read_only_directory_exits_2_and_leaves_existing_file
file_safety::a_read_only_target_is_refused_before_solving_unless_the_user_may_write_it
file_safety::another_users_file_in_a_sticky_directory_is_refused_with_advice_that_would_help
reliability::read_only_output_directory_exits_2_before_solving
"

if [ "$(id -u)" -ne 0 ]; then
    echo "skipped: .ci/unreachable_checkout.sh (not root: the tests cannot switch to nobody)"
    exit 0
fi

away=$(mktemp -d)
trap 'rm -rf "$away"' EXIT
[ "$(stat -c %a "$away")" = 700 ] || { echo ".ci/unreachable_checkout.sh: $away is not mode 0700" >&2; exit 1; }
git clone -q . "$away/plan"

# Seed: every entry of target/debug/{deps,build,.fingerprint} except plan's own units (those
# sharing a hash with a .fingerprint/plan-HASH directory), hard-linked (cp -l).
source_target="${CARGO_TARGET_DIR:-target}/debug"
hashes=$(find "$source_target/.fingerprint" -mindepth 1 -maxdepth 1 -name 'plan-*' -printf '%f\n' | sed 's/^plan-//')
for part in deps build .fingerprint; do
    mkdir -p "$away/target/debug/$part"
    [ -d "$source_target/$part" ] || continue
    find "$source_target/$part" -mindepth 1 -maxdepth 1 -printf '%f\n' |
        grep -v -E -e "-($(echo "$hashes" | paste -sd '|'))(\.|$)" |
        sed "s|^|$source_target/$part/|" |
        xargs -r -d '\n' cp -al -t "$away/target/debug/$part"
done

# Each entry is a test's path in the one integration-test crate, tests/suite (module::name).
tests=(--test suite)
names=()
for entry in $AS_NOBODY; do
    names+=("$entry")
done
log="$away/tests.log"
status=0
(cd "$away/plan" && CARGO_TARGET_DIR="$away/target" cargo test --no-fail-fast "${tests[@]}" -- --exact --nocapture "${names[@]}") \
    >"$log" 2>&1 || status=$?
passed=$(grep -c -E '^test .* \.\.\. ok$' "$log" || true)
if [ "$status" -ne 0 ] || [ "$passed" -ne ${#names[@]} ] || grep -q 'skipped:' "$log"; then
    cat "$log" >&2
    echo ".ci/unreachable_checkout.sh: FAILED: from a clone in the 0700 directory $away, $passed of" \
        "${#names[@]} as-nobody tests passed (exit $status; a 'skipped:' line counts as a failure)" >&2
    exit 1
fi
echo ".ci/unreachable_checkout.sh: passed: ${#names[@]} as-nobody tests from a clone in a 0700 directory"
