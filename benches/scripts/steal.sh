# Sourced by the benchmark scripts: the share of the machine's CPU time the hypervisor gave
# to other guests (steal) over a stretch of a run.

# the aggregate "cpu" line of /proc/stat: steal and total jiffies (user, nice, system,
# idle, iowait, irq, softirq, steal; guest time is already counted in user and nice)
jiffies() {
  awk '/^cpu /{t = 0; for (i = 2; i <= 9 && i <= NF; i++) t += $i; print (NF >= 9 ? $9 : 0), t}' /proc/stat
}

# steal share (%) since $1, an earlier output of `jiffies` ("-": no time passed)
steal_since() {
  jiffies | awk -v j0="$1" '{split(j0, a, " "); d = $2 - a[2]
    printf "%s", (d > 0 ? sprintf("%.1f", 100 * ($1 - a[1]) / d) : "-")}'
}
