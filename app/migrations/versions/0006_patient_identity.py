"""Patients: the clinic's identifiers and clinical facts (record number, unique; date of birth; diagnosis; surgery
date; the responsible clinician's account). All optional: existing patients get none.

Revision ID: 0006
Revises: 0005
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    # the copy-and-move of SQLite's batch mode (a foreign key cannot be added by ALTER), keeping AUTOINCREMENT
    with op.batch_alter_table("patients", table_kwargs={"sqlite_autoincrement": True}) as batch:
        batch.add_column(sa.Column("record_number", sa.String(40), nullable=True))
        batch.add_column(sa.Column("date_of_birth", sa.Date, nullable=True))
        batch.add_column(sa.Column("diagnosis", sa.String(300), nullable=False, server_default=""))
        batch.add_column(sa.Column("surgery_date", sa.Date, nullable=True))
        batch.add_column(sa.Column("responsible_clinician_id", sa.Integer, nullable=True))
        batch.create_foreign_key("fk_patients_responsible_clinician", "users", ["responsible_clinician_id"], ["id"])
        batch.create_index("ix_patients_record_number", ["record_number"], unique=True)
        batch.create_index("ix_patients_responsible_clinician_id", ["responsible_clinician_id"])


def downgrade() -> None:
    with op.batch_alter_table("patients", table_kwargs={"sqlite_autoincrement": True}) as batch:
        batch.drop_index("ix_patients_responsible_clinician_id")
        batch.drop_index("ix_patients_record_number")
        batch.drop_constraint("fk_patients_responsible_clinician", type_="foreignkey")
        for column in ("responsible_clinician_id", "surgery_date", "diagnosis", "date_of_birth", "record_number"):
            batch.drop_column(column)
