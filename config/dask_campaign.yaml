# Dask settings of a cluster that runs discus campaigns: the ones `discus campaign --workers N`
# gives its own local cluster (discus_ros.campaign.execution.LOCAL_CLUSTER_CONFIG; a test keeps
# the two equal). For a cluster started by hand, give this file to the scheduler and to every
# worker (docs/campaigns.md, "The workers' memory allocator"):
#   DASK_CONFIG=config/dask_campaign.yaml dask scheduler
#   DASK_CONFIG=config/dask_campaign.yaml dask worker tcp://HOST:8786 --nthreads 1
distributed:
  nanny:
    pre-spawn-environ:
      # glibc keeps up to 1 GiB of freed memory for the next run, and serves blocks up to
      # 32 MiB from its heap (Dask's 64 KiB trim threshold maps and unmaps every larger array
      # of a run: 25 times the page faults).
      MALLOC_TRIM_THRESHOLD_: '1073741824'
      MALLOC_MMAP_THRESHOLD_: '33554432'
  worker:
    profile:
      enabled: false          # no stack sample every 10 ms
    memory:
      monitor-interval: 1s    # the memory monitor once a second, not every 100 ms
  scheduler:
    work-stealing: false      # tasks are of equal size; stealing only moves them about
  admin:
    tick:
      interval: 1s            # the event-loop health check once a second
