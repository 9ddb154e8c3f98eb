/*
 * Latency probe of the response node for benchmarks/bench_ros.py --c-probe (issue 16, point 5).
 *
 * A compiled client on rcl (no executor): it publishes a WrenchStamped on WRENCH_TOPIC and
 * takes interface_loads_array messages from LOADS_TOPIC in an rcl wait set. Driven by its
 * standard input: at "go" it waits for a load message at rest (child CHILD_INDEX's force
 * exactly zero, after the benchmark reset the node), waits a random 0-2 ms, publishes a
 * 1 kN wrench at FRAME and prints, for the first load message reflecting it (force not
 * zero), two latencies in ms: to this process taking it (CLOCK_MONOTONIC), and to its
 * middleware's reception (received_timestamp, system clock), or "timeout N" when state N
 * (1: waiting for rest, 3: for the first load reflecting the wrench) took more than 2 s.
 * "quit" ends it. It prints "ready" once both topics are matched. Built by benchmarks/cprobe.py against the rcl
 * headers and libraries of the ROS 2 wheels.
 */
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <rcl/rcl.h>
#include <rcutils/allocator.h>
#include <rosidl_runtime_c/string_functions.h>
#include <std_msgs/msg/float64_multi_array.h>
#include <geometry_msgs/msg/wrench_stamped.h>

static long long now_ns(clockid_t clock) {
  struct timespec ts;
  clock_gettime(clock, &ts);
  return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int main(int argc, char ** argv) {
  if (argc != 5) {
    fprintf(stderr, "usage: probe LOADS_TOPIC WRENCH_TOPIC FRAME CHILD_INDEX\n");
    return 2;
  }
  const char * loads_topic = argv[1], * wrench_topic = argv[2], * frame = argv[3];
  int child = atoi(argv[4]);
  rcl_allocator_t allocator = rcl_get_default_allocator();
  rcl_init_options_t init_options = rcl_get_zero_initialized_init_options();
  if (rcl_init_options_init(&init_options, allocator) != RCL_RET_OK) return 1;
  rcl_context_t context = rcl_get_zero_initialized_context();
  if (rcl_init(0, NULL, &init_options, &context) != RCL_RET_OK) return 1;
  rcl_node_t node = rcl_get_zero_initialized_node();
  rcl_node_options_t node_options = rcl_node_get_default_options();
  if (rcl_node_init(&node, "c_probe", "", &context, &node_options) != RCL_RET_OK) return 1;
  rcl_subscription_t sub = rcl_get_zero_initialized_subscription();
  rcl_subscription_options_t sub_options = rcl_subscription_get_default_options();
  if (rcl_subscription_init(&sub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(std_msgs, msg, Float64MultiArray),
                            loads_topic, &sub_options) != RCL_RET_OK) return 1;
  rcl_publisher_t pub = rcl_get_zero_initialized_publisher();
  rcl_publisher_options_t pub_options = rcl_publisher_get_default_options();
  if (rcl_publisher_init(&pub, &node, ROSIDL_GET_MSG_TYPE_SUPPORT(geometry_msgs, msg, WrenchStamped),
                         wrench_topic, &pub_options) != RCL_RET_OK) return 1;
  rcl_wait_set_t wait_set = rcl_get_zero_initialized_wait_set();
  if (rcl_wait_set_init(&wait_set, 1, 0, 0, 0, 0, 0, &context, allocator) != RCL_RET_OK) return 1;
  /* __init sets the fields with defaults only: the rest starts zeroed here. */
  std_msgs__msg__Float64MultiArray loads;
  memset(&loads, 0, sizeof loads);
  std_msgs__msg__Float64MultiArray__init(&loads);
  geometry_msgs__msg__WrenchStamped wrench;
  memset(&wrench, 0, sizeof wrench);
  geometry_msgs__msg__WrenchStamped__init(&wrench);
  rosidl_runtime_c__String__assign(&wrench.header.frame_id, frame);
  wrench.wrench.force.x = 1000.0;
  wrench.wrench.force.y = wrench.wrench.force.z = 0.0;
  wrench.wrench.torque.x = wrench.wrench.torque.y = wrench.wrench.torque.z = 0.0;
  /* state: 0 idle, 1 waiting for rest, 2 waiting to send, 3 sent */
  int state = 0;
  long long send_at = 0, sent_mono = 0, sent_wall = 0, armed_at = 0;
  int matched_printed = 0;
  srand((unsigned)now_ns(CLOCK_MONOTONIC));
  for (;;) {
    struct pollfd in = {0, POLLIN, 0};
    if (state == 0 && poll(&in, 1, 0) > 0) {
      char line[64];
      if (!fgets(line, sizeof line, stdin)) break;
      if (strncmp(line, "go", 2) == 0) {
        state = 1;
        armed_at = now_ns(CLOCK_MONOTONIC);
      }
      else if (strncmp(line, "quit", 4) == 0) break;
    }
    if (!matched_printed) {
      size_t count = 0;
      rcl_subscription_get_publisher_count(&sub, &count);
      size_t subs = 0;
      rcl_publisher_get_subscription_count(&pub, &subs);
      if (count && subs) { printf("ready\n"); fflush(stdout); matched_printed = 1; }
    }
    if ((state == 1 || state == 3) && now_ns(CLOCK_MONOTONIC) - armed_at > 2000000000LL) {
      printf("timeout %d\n", state);
      fflush(stdout);
      state = 0;
    }
    if (state == 2 && now_ns(CLOCK_MONOTONIC) >= send_at) {
      long long wall = now_ns(CLOCK_REALTIME);
      wrench.header.stamp.sec = (int32_t)(wall / 1000000000LL);
      wrench.header.stamp.nanosec = (uint32_t)(wall % 1000000000LL);
      sent_mono = now_ns(CLOCK_MONOTONIC);
      sent_wall = now_ns(CLOCK_REALTIME);
      if (rcl_publish(&pub, &wrench, NULL) != RCL_RET_OK) {
        printf("timeout 2\n");
        fflush(stdout);
        state = 0;
        continue;
      }
      armed_at = sent_mono;
      state = 3;
    }
    rcl_wait_set_clear(&wait_set);
    rcl_wait_set_add_subscription(&wait_set, &sub, NULL);
    long long timeout = state == 2 ? send_at - now_ns(CLOCK_MONOTONIC) : 1000000LL;
    if (timeout < 0) timeout = 0;
    rcl_ret_t ret = rcl_wait(&wait_set, timeout);
    if (ret == RCL_RET_TIMEOUT) continue;
    if (ret != RCL_RET_OK) break;
    rmw_message_info_t info;
    while (rcl_take(&sub, &loads, &info, NULL) == RCL_RET_OK) {
      long long got_mono = now_ns(CLOCK_MONOTONIC);
      size_t i = 2 + 6 * (size_t)child;
      if (loads.data.size < i + 3) continue;
      double value = fabs(loads.data.data[i]) + fabs(loads.data.data[i + 1]) + fabs(loads.data.data[i + 2]);
      if (state == 1 && value == 0.0) {
        state = 2;      /* at rest: send after a random 0-2 ms */
        send_at = now_ns(CLOCK_MONOTONIC) + (long long)(rand() % 2000000);
      } else if (state == 3 && value > 0.0) {
        printf("%.6f %.6f\n", (got_mono - sent_mono) * 1e-6,
               (info.received_timestamp - sent_wall) * 1e-6);
        fflush(stdout);
        state = 0;
      }
    }
  }
  return 0;
}
