from nav_agent.eval.executors import ProcessExecutor, SerialExecutor


def square(x: int) -> int:
    return x * x


def test_process_pool_gives_the_serial_results():
    jobs = list(range(7))
    serial = sorted(SerialExecutor().run(square, jobs))
    pool = ProcessExecutor(workers=2)
    try:
        parallel = sorted(pool.run(square, jobs))
    finally:
        pool.close()
    assert parallel == serial == [x * x for x in jobs]
