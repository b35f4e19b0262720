"""The Jazzy main() idiom, once for every K11 node."""
import rclpy
from rclpy.executors import ExternalShutdownException

from .params import ParameterError


def run_node(node_class, logger_name: str, args=None) -> None:
    """Init, construct, spin until Ctrl-C (KeyboardInterrupt) or SIGTERM
    (ExternalShutdownException), clean up. A node that cannot start because of
    a parameter logs which one and exits with code 2."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        rclpy.spin(node)
    except ParameterError as exc:
        rclpy.logging.get_logger(logger_name).fatal(f'cannot start: {exc}')
        raise SystemExit(2)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
