"""A linear difference equation recovered from a sampled damped oscillation.

x(t) = exp(-gamma t) cos(omega t + phi) sampled every dt satisfies exactly

    x_n = c_1 x_{n-1} + c_2 x_{n-2},   c_1 = 2 exp(-gamma dt) cos(omega dt),
                                        c_2 = -exp(-2 gamma dt).

A user-built network with two weighted links (unknown constants c_1, c_2)
learns the recursion from the samples; gamma and omega follow from c_1, c_2,
and iterating the learned recursion reproduces the whole signal.

    python examples/damped_oscillator.py
"""

import numpy as np

import funcnets as fn
from funcnets.learn import fit


def recursion_network():
    net = fn.Network("difference equation")
    a, b = net.inputs("a", "b")                    # x_{n-1}, x_{n-2}
    net.output("x", net.neuron(fn.SUM, a, b, weights=["c_1", "c_2"]))
    return net


def main(gamma=0.3, omega=2.0, phi=0.4, dt=0.05, n=400):
    t = dt * np.arange(n)
    x = np.exp(-gamma * t) * np.cos(omega * t + phi)
    fitted = fit(recursion_network(), {"a": x[1:-1], "b": x[:-2], "x": x[2:]}, bases={})
    c1, c2 = fitted.coefficients("c_1"), fitted.coefficients("c_2")
    gamma_hat = -np.log(-c2) / (2 * dt)
    omega_hat = np.arccos(c1 / (2 * np.sqrt(-c2))) / dt
    print(f"c_1 = {c1:.15f}  (exact {2 * np.exp(-gamma * dt) * np.cos(omega * dt):.15f})")
    print(f"c_2 = {c2:.15f}  (exact {-np.exp(-2 * gamma * dt):.15f})")
    print(f"gamma: {gamma_hat:.12f} (error {abs(gamma_hat - gamma):.1e}); "
          f"omega: {omega_hat:.12f} (error {abs(omega_hat - omega):.1e})")
    sim = list(x[:2])
    for _ in range(n - 2):
        sim.append(float(fitted.predict(a=sim[-1], b=sim[-2])[0]))
    err = np.abs(np.array(sim) - x)
    print(f"one-step training max error {fitted.training_errors['x']['max']:.2e}; "
          f"free-run max error over {n} steps {err.max():.2e}")
    return err.max()


if __name__ == "__main__":
    main()
