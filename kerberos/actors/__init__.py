"""The actors of Kerberos, one module each. ``kerberos.stack.registry`` lists them."""
