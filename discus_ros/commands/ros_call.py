"""
``discus call SERVICE``: call a std_srvs/Trigger service of the nodes, as ``ros2 service call``.

``discus call get_modes`` prints the modal server's modes as a table (model, DOF, every mode's
number, frequency and description); ``--json`` prints the answer's document itself (what
``discus modes --json`` prints). Any other Trigger service (``reload_model``, ``reset``)
prints its ``success`` and ``message``. The service name resolves in the tool node's
namespace (``--ros-args -r __ns:=/skylab``, or give it absolute: ``/skylab/get_modes``).
Exit status 1 when the service is not found, or does not answer, within ``--timeout``; 1 too
when it answers ``success: false`` (the message printed). Docs: docs/ros.md, "Without
ros2cli".
"""

TRIGGER = 'std_srvs/srv/Trigger'


def add_arguments(parser):
    """Add the arguments of ``discus call``."""
    from discus_ros.commands.ros_tools import add_common_options
    parser.add_argument('service', metavar='SERVICE',
                        help='a std_srvs/Trigger service: get_modes, reload_model, reset, ...')
    parser.add_argument('--json', action='store_true',
                        help='print the answer as JSON (get_modes: its document)')
    add_common_options(parser, 'seconds to wait for the service and for its answer '
                               '(default 10)')


def modes_table(document):
    """Return the text table of a ``get_modes`` document (``discus modes --json``)."""
    modes = document.get('modes', [])
    lines = [f'{document.get("model", "?")}: {document.get("dof", "?")} DOF, '
             f'{document.get("rigid_body_modes", "?")} rigid-body modes, {len(modes)} elastic '
             'modes (get_modes)', '',
             f'{"Mode":>4}  {"Frequency (Hz)":>14}  {"Description":<36}  Dominant group']
    for m in modes:
        lines.append(f'{m["mode"]:>4}  {m["frequency_hz"]:>14.4f}  {m["description"]:<36}  '
                     f'{m["dominant"]}')
    return '\n'.join(lines)


def run(args):
    """Run ``discus call``."""
    import json

    from discus_ros.commands.ros_tools import domain, NotThere, report, Session
    from discus_ros.core.errors import InputError
    try:
        with Session('call', args.ros_args) as session:
            name = session.service(args.service)
            types = session.wait(lambda: session.service_types(name), args.timeout)
            if not types:
                raise NotThere(f'no service {name} within {args.timeout:g} s (ROS_DOMAIN_ID '
                               f'{domain()}: is the node running, in this namespace?)')
            if TRIGGER not in types:
                raise InputError(f'{name}: a {", ".join(types)} service; discus call calls '
                                 f'{TRIGGER} services only')
            answer = _call(session, name, args.timeout)
    except NotThere as exc:
        return report(exc)
    if name.rsplit('/', 1)[-1] == 'get_modes' and answer.success:
        try:
            document = json.loads(answer.message)
        except ValueError:
            raise InputError(f'{name}: the answer is not a get_modes JSON document') from None
        print(json.dumps(document, indent=2) if args.json else modes_table(document))
        return 0
    if args.json:
        print(json.dumps({'success': answer.success, 'message': answer.message}, indent=2))
    else:
        print(f'success: {"true" if answer.success else "false"}\nmessage: {answer.message}')
    return 0 if answer.success else 1


def _call(session, name, timeout):
    """Call Trigger service ``name``; return the response (NotThere on timeout)."""
    from std_srvs.srv import Trigger

    from discus_ros.commands.ros_tools import NotThere
    client = session.node.create_client(Trigger, name)
    if not session.wait(client.service_is_ready, timeout):
        raise NotThere(f'{name}: the service did not become ready within {timeout:g} s')
    future = client.call_async(Trigger.Request())
    if not session.wait(future.done, timeout):
        raise NotThere(f'{name}: no answer within {timeout:g} s')
    return future.result()
