"""A second Ray node on this machine, on loopback, for the tests: `python ray_node.py GCS_ADDRESS
CPUS TEMP_DIR`. It prints "up" once the node has joined and holds it until SIGTERM or SIGINT;
kill -9 of its process group takes the node down as a lost machine would.

(`ray start --address` refuses loopback node addresses for a second node unless the cluster is
opened to the network, so the node is started the way Ray's own `cluster_utils` starts one.)
"""

import signal
import sys

NODE_OBJECT_STORE_BYTES = 100 * 1024 * 1024


def main() -> None:
    from ray._private.node import Node
    from ray._private.parameter import RayParams

    gcs_address, cpus, temp_dir = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    params = RayParams(
        gcs_address=gcs_address,
        node_ip_address="127.0.0.1",
        num_cpus=cpus,
        object_store_memory=NODE_OBJECT_STORE_BYTES,
        include_log_monitor=False,
        node_manager_port=0,
        min_worker_port=0,
        max_worker_port=0,
        temp_dir=temp_dir,
    )
    Node(params, head=False, shutdown_at_exit=True, spawn_reaper=False)
    print("up", flush=True)
    signal.sigwait({signal.SIGTERM, signal.SIGINT})


if __name__ == "__main__":
    main()
