"""Results that last: one record per finished run (``record``), the committed ledger of them
(``ledger``), and the tables, claims and heat-maps rendered from records (``render``)."""
