"""Therapy plans: session presets of a patient or of the clinic (patient_id NULL), with the phases of a protocol
by weeks after surgery (app.models.plans).

Revision ID: 0007
Revises: 0006
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from app.store.tables import UTCDateTime

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "plans",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(200), nullable=False),
        sa.Column("patient_id", sa.Integer, sa.ForeignKey("patients.id"), nullable=True),
        sa.Column("mode", sa.String(32), nullable=False),
        sa.Column("mode_ar_deg", sa.Float, nullable=True),
        sa.Column("mode_pe_deg", sa.Float, nullable=True),
        sa.Column("mode_se_deg", sa.Float, nullable=True),
        sa.Column("stiffness", sa.JSON, nullable=False),
        sa.Column("duration_s", sa.Float, nullable=False),
        sa.Column("threshold", sa.JSON, nullable=True),
        sa.Column("range_of_motion", sa.JSON, nullable=True),
        sa.Column("phases", sa.JSON, nullable=False),
        sa.Column("notes", sa.Text, nullable=False),
        sa.Column("created_by", sa.String(64), nullable=False),
        sa.Column("created_at", UTCDateTime, nullable=False),
        sa.Column("updated_by", sa.String(64), nullable=False),
        sa.Column("updated_at", UTCDateTime, nullable=False),
        sqlite_autoincrement=True,
    )
    op.create_index("ix_plans_patient_id", "plans", ["patient_id"])


def downgrade() -> None:
    op.drop_table("plans")
